"""Read YAML presets into ``Preset`` objects, with errors that point at the line.

YAML is composed into nodes first so that every key path keeps its line; the
data then goes through pydantic once, and the first validation error becomes
one ``PresetError`` naming file, line and key path (with the likely intended
key for a near-miss).
"""

from __future__ import annotations

import difflib
import re
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import PresetError
from ..images import image_size
from .model import Preset

Path_ = tuple[str | int, ...]


def _walk(node: yaml.Node, path: Path_, lines: dict[Path_, int], file: str) -> None:
    """Record the 1-based line of every key path below ``node``; refuse duplicate keys."""
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        seen: set[Any] = set()
        for key_node, value_node in node.value:
            key = key_node.value
            if key in seen:
                raise PresetError(
                    "duplicate key", file=file, line=key_node.start_mark.line + 1,
                    key=_dotted(path + (key,)),
                )  # fmt: skip
            seen.add(key)
            lines[path + (key,)] = key_node.start_mark.line + 1
            _walk(value_node, path + (key,), lines, file)
            lines.setdefault(path + (key, "<value>"), value_node.start_mark.line + 1)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _walk(item, path + (i,), lines, file)


def _dotted(path: Path_) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _model_at(path: Path_) -> type[BaseModel] | None:
    """The pydantic model that validates the mapping at ``path``, for key suggestions."""
    model: Any = Preset
    for part in path:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part) if isinstance(part, str) else None
        if field is None:
            return None
        ann = field.annotation
        args = getattr(ann, "__args__", ())
        candidates = [ann, *args]
        model = next(
            (c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)), None
        )
        if model is None:
            return None
    return model


def _line_for(path: Path_, lines: dict[Path_, int], *, value: bool) -> int | None:
    if value and path + ("<value>",) in lines:
        return lines[path + ("<value>",)]
    for cut in range(len(path), -1, -1):
        if path[:cut] in lines:
            return lines[path[:cut]]
    return None


def _error_from_validation(exc: ValidationError, lines: dict[Path_, int], file: str) -> PresetError:
    err = exc.errors(include_url=False)[0]
    path: Path_ = tuple(p for p in err["loc"] if isinstance(p, (str, int)) and not (
        isinstance(p, str) and ("[" in p or p.startswith("function-")))
    )  # fmt: skip
    kind = err["type"]
    if kind == "extra_forbidden":
        key = path[-1]
        message = f"unknown key {key!r}"
        model = _model_at(path[:-1])
        if model is not None and isinstance(key, str):
            close = difflib.get_close_matches(key, list(model.model_fields), n=1, cutoff=0.6)
            if close:
                message += f" (did you mean {close[0]!r}?)"
            else:
                message += f"; allowed: {', '.join(model.model_fields)}"
        return PresetError(message, file=file, line=_line_for(path, lines, value=False),
                           key=_dotted(path))  # fmt: skip
    if kind == "missing":
        return PresetError("required key is missing", file=file,
                           line=_line_for(path[:-1], lines, value=False), key=_dotted(path))  # fmt: skip
    if kind == "reference":
        path = tuple(err["ctx"]["path"])
        return PresetError(err["msg"], file=file, line=_line_for(path, lines, value=True),
                           key=_dotted(path))  # fmt: skip
    message = err["msg"].removeprefix("Value error, ")
    if kind == "too_short":
        message = f"needs at least {err['ctx']['min_length']} entry (got none)"
    elif kind == "too_long":
        message = f"takes at most {err['ctx']['max_length']} entries"
    elif "input" in err and kind not in ("model_type", "dict_type", "value_error"):
        message += f" (got {err['input']!r})"
    return PresetError(
        message, file=file, line=_line_for(path, lines, value=True), key=_dotted(path)
    )


def compose_yaml(text: str, file: str) -> tuple[Any, dict[Path_, int]]:
    """The data of YAML ``text`` and the 1-based line of every key path in it.

    PresetError (naming ``file`` and the line) for a syntax error or a duplicate key.
    Also used by the catalogue loader, so both formats report errors alike.
    """
    lines: dict[Path_, int] = {}
    try:
        loader = yaml.SafeLoader(text)
        try:
            node = loader.get_single_node()
            if node is not None:
                _walk(node, (), lines, file)
            data = loader.construct_document(node) if node is not None else {}
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        raise PresetError(
            f"YAML syntax error: {exc.problem or exc.context}", file=file, line=line
        ) from None
    except yaml.YAMLError as exc:
        raise PresetError(f"YAML error: {exc}", file=file) from None
    return data, lines


def load_preset_text(
    text: str,
    file: str = "<preset>",
    *,
    default_name: str | None = None,
    source_dir: Path | None = None,
    allow_external_textures: bool = False,
) -> Preset:
    """Parse and validate preset YAML ``text``; ``file`` names it in errors.

    Texture paths are relative to ``source_dir`` (the preset file's folder) and
    must stay inside it unless ``allow_external_textures``.
    """
    data, lines = compose_yaml(text, file)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise PresetError("a preset must be a mapping of keys to values", file=file, line=1)
    if default_name is not None and "name" not in data:
        data = {"name": default_name, **data}
    try:
        preset = Preset.model_validate(data)
    except ValidationError as exc:
        raise _error_from_validation(exc, lines, file) from None
    folder = (source_dir or Path.cwd()).resolve()
    _check_textures(preset, folder, allow_external_textures, lines, file)
    preset._source_dir = folder
    return preset


def _check_textures(
    preset: Preset, folder: Path, allow_external: bool, lines: dict[Path_, int], file: str
) -> None:
    """PresetError for a texture that is missing, not an image, or outside ``folder``."""
    for name, decl in preset.materials.items():
        if decl.texture is None:
            continue
        key: Path_ = ("materials", name, "texture")

        def fail(message: str, key: Path_ = key) -> PresetError:
            return PresetError(message, file=file, line=_line_for(key, lines, value=True),
                               key=_dotted(key))  # fmt: skip

        path = (folder / decl.texture).resolve()
        if not allow_external and not path.is_relative_to(folder):
            raise fail(f"texture {decl.texture!r} is outside the preset's folder "
                       "(--allow-external-textures permits it)")  # fmt: skip
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            raise fail(f"texture file {decl.texture!r} not found") from None
        except OSError as exc:
            raise fail(f"texture file {decl.texture!r} cannot be read: {exc.strerror}") from None
        if image_size(data) is None:
            raise fail(f"texture file {decl.texture!r} is not a readable PNG or JPEG image")


def _default_name(stem: str) -> str:
    """A valid preset name made from a file stem ("My Planet" -> "my-planet")."""
    name = re.sub(r"[^a-z0-9_-]+", "-", stem.lower()).strip("-_")[:64]
    return name or "preset"


def load_preset(path: str | Path, *, allow_external_textures: bool = False) -> Preset:
    """Load the preset file at ``path``; its name defaults to the file stem."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PresetError("preset file not found", file=str(path)) from None
    except IsADirectoryError:
        raise PresetError("is a folder, not a preset file", file=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PresetError(f"cannot read preset: {exc}", file=str(path)) from None
    return load_preset_text(
        text,
        str(path),
        default_name=_default_name(p.stem),
        source_dir=p.parent,
        allow_external_textures=allow_external_textures,
    )


def _builtin_dir() -> Path:
    return Path(str(resources.files("planetbake") / "presets"))


def builtin_names() -> list[str]:
    """Names of the presets shipped with the package, sorted."""
    return sorted(p.stem for p in _builtin_dir().glob("*.yaml"))


def builtin_path(name: str) -> Path:
    """The file of built-in preset ``name``; PresetError for an unknown name."""
    names = builtin_names()
    if name not in names:
        close = difflib.get_close_matches(name, names, n=1)
        hint = (
            f" (did you mean {close[0]!r}?)" if close else f"; built-in presets: {', '.join(names)}"
        )
        raise PresetError(f"no built-in preset {name!r}{hint}", file="--preset")
    return _builtin_dir() / f"{name}.yaml"


def with_overrides(
    preset: Preset,
    *,
    seed: int | None = None,
    lod: int | None = None,
    formats: tuple[str, ...] | None = None,
) -> Preset:
    """``preset`` with the CLI's --seed and --lod applied, validated again.

    ``lod`` becomes the most detailed level; the coarser levels keep their
    distance below it, and levels that would fall below 0 are dropped.
    """
    data = preset.canonical()
    if seed is not None:
        data["seed"] = seed
    if lod is not None:
        shift = lod - preset.planet.lods[0]
        data["planet"]["lods"] = [n + shift for n in preset.planet.lods if n + shift >= 0]
    if formats:
        data["output"]["formats"] = list(dict.fromkeys(formats))
    try:
        out = Preset.model_validate(data)
    except ValidationError as exc:
        flag = "--lod" if lod is not None and "lods" in str(exc) else "--seed"
        raise PresetError(exc.errors(include_url=False)[0]["msg"], file=flag) from None
    out._source_dir = preset.source_dir
    return out
