"""The maps of a bake (``output.maps``) held to the manifest's ``maps`` entry.

The entry names a projection and kinds of ``formats``' tables and lists exactly
their files (``formats.map_files``); each file is a PNG of its kind's channels and
bit depth at the entry's width and height, with good chunks; a height map carries
the entry's altitudes of 0 and 65535 in its tEXt chunks and decodes; a biome map's
pixels are each an index into the entry's ``biomes`` names (an RGB map's pixels are
not decoded: its chunks' CRCs are checked).
"""

from __future__ import annotations

import functools
from pathlib import Path

from ..formats import MAP_KINDS, PROJECTIONS, map_files
from ..guarded import LIMITS, UnsafeInputError, clip, read_bytes
from ..images import COLOR_TYPES, check_png_chunks, decode_gray, image_size, png_format, png_texts
from .manifest import MANIFEST
from .report import CheckRun
from .runner import Emit, run_check

# The height map's tEXt keywords (writers/maps.py writes them; check reads no writer).
TEXT_MIN, TEXT_MAX = "planetbake:min_altitude", "planetbake:max_altitude"


def check_maps(root: Path, manifest: dict | None) -> list[CheckRun]:
    """The checks of the maps the manifest lists (none without a ``maps`` entry)."""
    entry = manifest.get("maps") if isinstance(manifest, dict) else None
    if entry is None:
        return []
    runs = [run_check("maps.manifest", MANIFEST, functools.partial(check_entry, entry))]
    if any(r.findings for r in runs):
        return runs
    for kind in entry["kinds"]:
        for rel in map_files(kind, entry["projection"]):
            runs.append(run_check("maps.image", rel, functools.partial(check_image, root, rel, kind, entry)))  # fmt: skip
    return runs


def check_entry(entry: object, emit: Emit) -> None:
    """The entry's projection, kinds, faces and files agree with the tables."""
    if not isinstance(entry, dict):
        emit("/maps", "is not an object")
        return
    projection = entry.get("projection")
    if projection not in PROJECTIONS:
        emit("/maps/projection", f"{clip(projection)} is not a projection")
        return
    kinds = entry.get("kinds")
    if not isinstance(kinds, list) or not kinds or any(k not in MAP_KINDS for k in kinds):
        emit("/maps/kinds", f"{clip(kinds)} are not map kinds")
        return
    faces = [f for f in PROJECTIONS[projection].faces if f]
    if entry.get("faces") != faces:
        emit("/maps/faces", f"{clip(entry.get('faces'))}, expected {faces}")
    files = [name for kind in kinds for name in map_files(kind, projection)]
    if entry.get("files") != files:
        emit("/maps/files", f"{clip(entry.get('files'))}, expected {files}")
    for key in ("width", "height"):
        if not isinstance(entry.get(key), int) or entry[key] < 1:
            emit(f"/maps/{key}", f"{clip(entry.get(key))} is not a size in pixels")
    aspect = PROJECTIONS[projection].aspect
    if isinstance(entry.get("width"), int) and entry.get("height") != entry["width"] // aspect:
        emit("/maps/height", f"{entry.get('height')}, expected width / {aspect}")
    low, high = entry.get("min_altitude"), entry.get("max_altitude")
    if not all(isinstance(v, int | float) for v in (low, high)) or not low < high:  # type: ignore[operator]
        emit("/maps", f"min_altitude {low!r} and max_altitude {high!r} are not increasing")
    names = entry.get("biomes")
    if "biome" in kinds and not (
        isinstance(names, list) and names and all(isinstance(n, str) and n for n in names)
    ):
        emit("/maps/biomes", f"{clip(names)} is not a list of biome names (the biome map's)")


def check_image(root: Path, rel: str, kind: str, entry: dict, emit: Emit) -> None:
    """One map file: its format, size, chunks, and a height map's text and pixels."""
    try:
        data = read_bytes(root / rel, limit=LIMITS["map"], root=root)
    except UnsafeInputError as exc:
        emit("", exc.reason)
        return
    spec = MAP_KINDS[kind]
    want = (spec.bit_depth, COLOR_TYPES[spec.channels])
    got = png_format(data)
    if got != want:
        emit("IHDR", f"bit depth and colour type {got}, expected {want} for a {kind} map")
        return
    found = image_size(data)
    if found is None or found[1:] != (entry["width"], entry["height"]):
        size = f"{found[1]} x {found[2]}" if found else "no size"
        emit("IHDR", f"{size}, the manifest says {entry['width']} x {entry['height']}")
        return
    try:
        check_png_chunks(data)
    except ValueError as exc:
        emit("", str(exc))
        return
    if kind == "biome":
        try:
            pixels, _ = decode_gray(data)
        except ValueError as exc:
            emit("IDAT", str(exc))
            return
        names = entry.get("biomes")
        count = len(names) if isinstance(names, list) else 0
        if pixels.size and int(pixels.max()) >= count:
            emit("IDAT", f"biome index {int(pixels.max())} has no name ({count} biomes listed)")
        return
    if kind != "height":
        return
    texts = png_texts(data)
    for keyword, value in ((TEXT_MIN, entry["min_altitude"]), (TEXT_MAX, entry["max_altitude"])):
        if texts.get(keyword) != repr(float(value)):
            emit(
                "tEXt",
                f"{keyword} is {clip(texts.get(keyword))}, the manifest says {value!r}",
            )
    try:
        decode_gray(data)
    except ValueError as exc:
        emit("IDAT", str(exc))
