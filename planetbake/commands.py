"""What the CLI commands do, as library functions returning plain data."""

from __future__ import annotations

from .errors import PresetError
from .output import check_output_root, write_outputs
from .pipeline import StageCallback, bake
from .preset import Preset, builtin_names, builtin_path, load_preset
from .preset.loader import with_overrides


def resolve_preset(
    preset_file: str | None, preset_name: str | None, *, allow_external_textures: bool = False
) -> Preset:
    """The preset a command names: a file, a built-in name, or the embedded default."""
    if preset_file and preset_name:
        raise PresetError("give a preset file or --preset NAME, not both", file="--preset")
    if preset_file:
        return load_preset(preset_file, allow_external_textures=allow_external_textures)
    if preset_name:
        return load_preset(builtin_path(preset_name))
    return Preset()


def bake_command(
    preset_file: str | None,
    preset_name: str | None,
    out: str,
    *,
    seed: int | None = None,
    lod: int | None = None,
    formats: tuple[str, ...] = (),
    allow_external_textures: bool = False,
    progress: StageCallback | None = None,
) -> dict:
    """Load, override, bake and write; returns the JSON summary."""
    preset = resolve_preset(
        preset_file, preset_name, allow_external_textures=allow_external_textures
    )
    preset = with_overrides(preset, seed=seed, lod=lod, formats=formats or None)
    root = check_output_root(out)
    timings: dict[str, float] = {}

    def on_stage(name: str, seconds: float) -> None:
        timings[name] = seconds
        if progress is not None:
            progress(name, seconds)

    scene = bake(preset, on_stage)
    result = write_outputs(scene, preset, root, timings)
    if progress is not None:
        progress("write", result.manifest["timings"]["write"])
    return {"folder": str(result.folder), **result.manifest}


def list_presets() -> list[dict]:
    """Name and description of the embedded default and every built-in preset."""
    rows = [{"name": "default", "description": "the embedded default (planetbake build)"}]
    for name in builtin_names():
        p = load_preset(builtin_path(name))
        rows.append({"name": name, "description": p.description})
    return rows


__all__ = ["bake_command", "list_presets", "resolve_preset"]
