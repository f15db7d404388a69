"""A catalogue file -> validated jobs, each with a content key; nothing runs here.

Every job's preset is the source preset with the sweep values set, then the
seed, the level of detail and the formats applied (``with_overrides``), and
validated: a bad catalogue is refused whole, before any job starts.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from .. import __version__
from ..errors import PresetError
from ..guarded import LIMITS, UnsafeInputError, clip, inside, read_bytes
from ..preset import Preset, builtin_names, builtin_path, load_preset, load_preset_text
from ..preset.loader import (
    _dotted,
    _error_from_validation,
    _line_for,
    _read_textures,
    compose_yaml,
    with_overrides,
)
from .model import MAX_JOBS, MAX_SEED, Catalogue, SeedRange

Path_ = tuple[str | int, ...]


@dataclass(frozen=True)
class Job:
    """One bake of a catalogue: what to bake and where.

    preset: the canonical preset (plain JSON data, sweeps, seed, LOD and formats
    applied); source_dir: the folder its texture paths are relative to; key: the
    sha256 hex of everything that decides the output bytes; folder: the job's
    folder name under the catalogue's output root (a readable slug + the key);
    source_file: the preset file it was made from (None for a built-in).
    """

    index: int
    label: str  # the preset as the catalogue names it
    seed: int
    sweep: tuple[tuple[str, Any], ...]
    preset: dict = field(compare=False, repr=False)
    source_dir: str | None
    key: str
    folder: str
    allow_external_textures: bool = False
    source_file: str | None = None

    @property
    def name(self) -> str:
        """The preset's name: the bake's own folder inside the job folder."""
        return self.preset["name"]

    @property
    def formats(self) -> tuple[str, ...]:
        """The formats the job writes: its preset's, else its target's."""
        from ..targets import DEFAULT, TARGETS

        output = self.preset["output"]
        return tuple(output["formats"] or TARGETS[output.get("target") or DEFAULT].formats)

    @property
    def inputs(self) -> tuple[Path, ...]:
        """The files the job reads: its preset file (if any), its textures and its
        terrain maps (``kind: map``)."""
        paths = [Path(self.source_file)] if self.source_file else []
        folder = Path(self.source_dir) if self.source_dir else Path.cwd()
        for decl in self.preset.get("materials", {}).values():
            if decl.get("texture"):
                paths.append(folder / decl["texture"])
        for layer in self.preset.get("terrain", {}).get("layers", []):
            if layer.get("path"):
                paths.append(folder / layer["path"])
        return tuple(paths)

    def to_preset(self) -> Preset:
        """The job's Preset, through the same loader as a preset file (so it is
        validated, and its textures read, exactly as ``planetbake build`` would)."""
        return load_preset_text(
            json.dumps(self.preset),
            f"{self.folder}/preset.yaml",
            source_dir=Path(self.source_dir) if self.source_dir else None,
            allow_external_textures=self.allow_external_textures,
        )

    def describe(self) -> dict:
        """The job's identity as plain data (catalogue.json, job.json)."""
        return {
            "key": self.key,
            "folder": self.folder,
            "preset": self.label,
            "name": self.name,
            "seed": self.seed,
            "sweep": dict(self.sweep),
            "formats": list(self.formats),
            "lod": self.preset["planet"]["lods"][0],
        }


# --- keys ------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def code_hash(root: str | None = None) -> str:
    """sha256 hex of planetbake's source: every .py, .c and built-in preset under ``root``
    (default the installed package), by relative path, in sorted order."""
    base = Path(root) if root else Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    files = sorted(
        p
        for p in base.rglob("*")
        if p.suffix in (".py", ".c", ".yaml") and "__pycache__" not in p.parts
    )
    for p in files:
        rel = p.relative_to(base).as_posix().encode()
        data = p.read_bytes()
        h.update(len(rel).to_bytes(4, "little") + rel + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def texture_hashes(preset: Preset) -> dict[str, str]:
    """sha256 hex of each material's texture file, by material name, and of each
    terrain map layer's file, by ``terrain.layers[i]`` (inputs the canonical preset
    names only by path): the bytes read and decoded when the preset was loaded, else
    (a preset built in memory) read now."""
    out = {}
    kept = preset.textures
    for name, decl in sorted(preset.materials.items()):
        if decl.texture is not None:
            data = kept.get(decl.texture)
            if data is None:
                folder = preset.source_dir or Path.cwd()
                data = read_bytes(folder / decl.texture, limit=LIMITS["texture"])
            out[name] = hashlib.sha256(data).hexdigest()
    for i, layer in enumerate(preset.terrain.layers):  # the height maps (kind: map) too
        if layer.path is not None:
            data = kept.get(layer.path)
            if data is None:
                folder = preset.source_dir or Path.cwd()
                data = read_bytes(folder / layer.path, limit=LIMITS["map"])
            out[f"terrain.layers[{i}]"] = hashlib.sha256(data).hexdigest()
    return out


def job_key(preset: Preset, *, code: str | None = None) -> str:
    """sha256 hex of the canonical ``preset`` (sweeps, seed, LOD and formats already
    applied), its textures, the output options, planetbake's version and code hash."""
    canonical = preset.canonical()
    record = {
        "preset": canonical,
        "textures": texture_hashes(preset),
        "seed": canonical["seed"],
        "output": {"formats": canonical["output"]["formats"], "lod": canonical["planet"]["lods"]},
        "planetbake": __version__,
        "code": code or code_hash(),
    }
    text = json.dumps(record, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def slug(name: str, seed: int, sweep: tuple[tuple[str, Any], ...], key: str) -> str:
    """A readable folder name: 'earthlike-s3-max_deformation0.1-<12 hex of the key>'."""
    parts = [name, f"s{seed}"]
    for dotted, value in sweep:
        text = json.dumps(value, sort_keys=True) if not isinstance(value, str) else value
        parts.append(dotted.rsplit(".", 1)[-1] + text)
    readable = re.sub(r"[^a-z0-9_.-]+", "_", "-".join(parts).lower()).strip("._-")[:60]
    return f"{readable}-{key[:12]}"


# --- loading and expansion -------------------------------------------------------------


class _Where:
    """Builds PresetErrors that point into the catalogue file."""

    def __init__(self, file: str, lines: dict[Path_, int]):
        self.file, self.lines = file, lines

    def error(self, path: Path_, message: str, *, value: bool = True) -> PresetError:
        return PresetError(
            message,
            file=self.file,
            line=_line_for(path, self.lines, value=value),
            key=_dotted(path),
        )


def _validation_error(exc: ValidationError, where: _Where) -> PresetError:
    err = exc.errors(include_url=False)[0]
    if err["type"] == "extra_forbidden":  # suggestions from the catalogue's own models
        path = tuple(p for p in err["loc"] if isinstance(p, str | int))
        key = path[-1]
        model: Any = Catalogue
        if len(path) >= 3 and path[0] == "rows":
            from .model import Row

            model = Row
        close = difflib.get_close_matches(str(key), list(model.model_fields), n=1, cutoff=0.6)
        hint = (
            f" (did you mean {close[0]!r}?)"
            if close
            else (f"; allowed: {', '.join(model.model_fields)}")
        )
        return where.error(path, f"unknown key {key!r}{hint}", value=False)
    return _error_from_validation(exc, where.lines, where.file)


def load_catalogue(path: str | Path) -> tuple[Catalogue, dict[Path_, int]]:
    """The validated Catalogue at ``path`` and the line of every key path in it."""
    file = str(path)
    try:
        data = read_bytes(path, limit=LIMITS["preset"])
    except UnsafeInputError as exc:
        raise PresetError(exc.reason, file=file) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise PresetError("is not UTF-8 text", file=file) from None
    raw, lines = compose_yaml(text, file)
    if not isinstance(raw, dict):
        raise PresetError("a catalogue must be a mapping of keys to values", file=file, line=1)
    try:
        return Catalogue.model_validate(raw), lines
    except ValidationError as exc:
        raise _validation_error(exc, _Where(file, lines)) from None


def _source(
    label: str, base: Path, at: Path_, where: _Where, external_files: bool, external_textures: bool
) -> tuple[Preset, Path | None]:
    """The preset a catalogue entry names (a built-in, 'default', or a file beside the
    catalogue) and its file (None for a built-in). A file must resolve inside the
    catalogue's folder unless ``external_files`` (the command line's opt-out)."""
    if label == "default":
        return Preset(), None
    if "/" not in label and not label.endswith((".yaml", ".yml")):
        if label not in builtin_names():
            close = difflib.get_close_matches(label, builtin_names(), n=1)
            hint = (
                f" (did you mean {close[0]!r}?)"
                if close
                else (f"; built-in presets: default, {', '.join(builtin_names())}")
            )
            raise where.error(at, f"no built-in preset {clip(label)}{hint}")
        return load_preset(builtin_path(label)), None
    file = base / label
    if not external_files and not inside(file, base):
        raise where.error(
            at,
            f"preset file {clip(label)} is outside the catalogue's folder "
            "(--allow-external-textures permits it)",
        )
    if not file.is_file():
        raise where.error(at, f"preset file {clip(label)} not found (relative to {base})")
    return load_preset(file, allow_external_textures=external_textures), file


def set_dotted(data: dict, dotted: str, value: Any) -> None:
    """Set ``data``'s entry at 'a.b.0.c' to ``value``; KeyError naming the first
    part that does not exist (with the closest existing key)."""
    parts = dotted.split(".")
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = ".".join(parts[:i]) or "the preset"
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise KeyError(f"{where} has {len(node)} entries; no index {part!r}")
            if last:
                node[int(part)] = value
            node = node[int(part)]
        elif isinstance(node, dict):
            if part not in node and not (last and where.startswith("materials")):
                close = difflib.get_close_matches(part, [str(k) for k in node], n=1, cutoff=0.6)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise KeyError(f"no preset key {part!r} in {where}{hint}")
            if last:
                node[part] = value
            node = node[part]
        else:
            raise KeyError(f"{where} is a value, not a mapping or a list")


def _variant(
    source: Preset,
    assignments: list[tuple[str, Any, Path_]],
    seed: int | None,
    lod: int | None,
    formats: tuple[str, ...] | None,
    label: str,
    where: _Where,
    external_textures: bool,
) -> Preset:
    """``source`` with the dotted assignments set, then the seed, LOD and formats;
    textures it names that its source did not are read here (``_textures``)."""
    data = copy.deepcopy(source.canonical())
    for dotted, value, at in assignments:
        if dotted in ("name", "seed"):
            raise where.error(at, f"{dotted!r} cannot be swept or set (seeds go in 'seeds')")
        try:
            set_dotted(data, dotted, value)
        except KeyError as exc:
            raise where.error(
                at[:-1] if isinstance(at[-1], int) else at, exc.args[0], value=False
            ) from None
    try:
        preset = Preset.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        loc = ".".join(str(p) for p in err["loc"])
        at = next(
            (a for d, _, a in assignments if loc.startswith(d) or d.startswith(loc)),
            assignments[-1][2] if assignments else (),
        )
        got = f" (got {clip(err['input'])})" if "input" in err else ""
        message = err["msg"].removeprefix("Value error, ")
        raise where.error(at, f"preset {label!r}: {loc}: {message}{got}") from None
    preset._source_dir = source.source_dir
    preset._textures = _textures(preset, source, assignments, label, where, external_textures)
    try:
        return with_overrides(preset, seed=seed, lod=lod, formats=formats)
    except PresetError as exc:
        raise where.error(("lod",), f"preset {label!r}: {exc.detail}") from None


def _textures(
    preset: Preset,
    source: Preset,
    assignments: list[tuple[str, Any, Path_]],
    label: str,
    where: _Where,
    external: bool,
) -> dict[str, bytes]:
    """The texture bytes of a job's preset, read and decoded as a preset file's are
    (the source's own carry over); a bad one is an error at the catalogue entry
    that set it."""
    kept = source.textures
    paths = [d.texture for d in preset.materials.values()]
    paths += [layer.path for layer in preset.terrain.layers]  # the height maps (kind: map)
    if all(path is None or path in kept for path in paths):
        return kept
    folder = source.source_dir or Path.cwd()
    try:
        return _read_textures(preset, folder, external, {}, where.file)
    except PresetError as exc:
        # The entry that set this texture (a sweep value or a row's key), else the
        # last one that set any.
        at = next((a for d, _, a in reversed(assignments) if d == exc.key), None)
        if at is None:
            at = next((a for d, _, a in reversed(assignments) if d.endswith(".texture")), ())
        raise where.error(at, f"preset {label!r}: {exc.key}: {exc.detail}") from None


def expand(
    path: str | Path,
    *,
    lod: int | None = None,
    formats: tuple[str, ...] | None = None,
    allow_external: bool = False,
) -> tuple[Catalogue, list[Job]]:
    """The catalogue at ``path`` and its jobs, every preset validated.

    ``lod`` and ``formats`` override the catalogue's; ``allow_external`` (the
    command line's ``--allow-external-textures``) accepts preset files outside the
    catalogue's folder and textures outside each preset's. Order: the product
    (presets, then sweep combinations in the file's order, then seeds), then the
    rows. The number of jobs is known, and bounded, before any is made.
    PresetError naming the catalogue file, line and key for anything wrong,
    including two entries that make the same job.
    """
    cat, lines = load_catalogue(path)
    where = _Where(str(path), lines)
    base = Path(path).resolve().parent
    lod = lod if lod is not None else cat.lod
    formats = formats or cat.formats
    textures = allow_external or cat.allow_external_textures
    keys = list(cat.sweep)
    seeds = cat.seed_values()
    n = len(cat.presets) * math.prod(len(v) for v in cat.sweep.values()) * len(seeds)
    n += len(cat.rows)
    if n > MAX_JOBS:
        raise where.error((), f"expands to {n:,} jobs; at most {MAX_JOBS:,}", value=False)
    _repeats(cat, where)
    planned: list[tuple[str, Preset, list[tuple[str, Any, Path_]], int | None, Path_]] = []
    sources: dict[str, tuple[Preset, Path | None]] = {}
    for i, label in enumerate(cat.presets):
        sources[label] = _source(label, base, ("presets", i), where, allow_external, textures)
        for combo in itertools.product(*(range(len(cat.sweep[k])) for k in keys)):
            sets: list[tuple[str, Any, Path_]] = [
                (k, cat.sweep[k][j], ("sweep", k, j)) for k, j in zip(keys, combo, strict=True)
            ]
            for seed in seeds:
                planned.append((label, sources[label][0], sets, seed, ("presets", i)))
    for r, row in enumerate(cat.rows):
        if row.preset not in sources:
            sources[row.preset] = _source(
                row.preset, base, ("rows", r, "preset"), where, allow_external, textures
            )
        sets = [(k, v, ("rows", r, "set", k)) for k, v in row.set.items()]
        planned.append((row.preset, sources[row.preset][0], sets, row.seed, ("rows", r)))
    jobs: list[Job] = []
    seen: dict[str, Path_] = {}
    for label, source, sets, seed, at in planned:
        preset = _variant(source, sets, seed, lod, formats, label, where, textures)
        key = job_key(preset)
        if key in seen:
            raise where.error(at, f"makes the same job as {_dotted(seen[key])}", value=False)
        seen[key] = at
        sweep = tuple((k, v) for k, v, _ in sets)
        file = sources[label][1]
        jobs.append(
            Job(
                index=len(jobs),
                label=label,
                seed=preset.seed,
                sweep=sweep,
                preset=preset.canonical(),
                source_dir=str(preset.source_dir) if preset.source_dir else None,
                key=key,
                folder=slug(preset.name, preset.seed, sweep, key),
                allow_external_textures=textures,
                source_file=str(file) if file is not None else None,
            )
        )
    return cat, jobs


def _repeats(cat: Catalogue, where: _Where) -> None:
    """PresetError at the entry that repeats an earlier one (a seed, a sweep value, a
    preset), or at a seed range past the largest seed, before any job is made."""
    if isinstance(cat.seeds, SeedRange):
        last = cat.seeds.start + cat.seeds.count - 1
        if last > MAX_SEED:
            raise where.error(
                ("seeds", "count"),
                f"the range ends at seed {last:,}, past the largest seed {MAX_SEED:,}",
            )
    lists: list[tuple[Path_, Any]] = [(("presets",), cat.presets)]
    if not isinstance(cat.seeds, SeedRange):
        lists.append((("seeds",), cat.seeds))
    lists += [(("sweep", k), values) for k, values in cat.sweep.items()]
    for at, values in lists:
        first: dict[str, int] = {}
        for j, value in enumerate(values):
            text = json.dumps(value, sort_keys=True)
            if text in first:
                where_first = _dotted((*at, first[text]))
                raise where.error((*at, j), f"repeats {where_first} (the same jobs twice)")
            first[text] = j
