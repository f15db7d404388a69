"""The file formats a bake writes: the one table every part of planetbake reads.

Preset and catalogue validation (``output.formats``), the bake folder (which
files a Scene becomes), ``check`` (which files are glTF, which USD), ``preview``
and ``view`` (the scene file of a folder), the catalogue gallery and the bake
targets read this table; the writers register against it (``writers.register``
refuses a name it does not list, and ``writers`` imports each format's
``writer`` module). A new format is one row here and one writer module.

This module imports nothing of planetbake: it sits below everything that names a
format.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Family = Literal["gltf", "usd"]


@dataclass(frozen=True)
class Format:
    """One format.

    name: the preset's and the command line's name (``--format``); suffix: the
    main file's suffix (``planet<suffix>``); family: which checks and readers
    apply; lod_files: written part by part too, beside the main file: each planet
    LOD (``planet_LOD<n>``, with the target's ``lod_files``), each prototype
    (``assets/<prototype>``) and each collider file (USD carries LODs as variants
    and assets as layers of its own); writer: the module that registers its
    writer; summary: for the preset's documentation.
    """

    name: str
    suffix: str
    family: Family
    lod_files: bool
    writer: str
    summary: str


# In the order targets list them (a target's record, and so the files, keep it).
FORMATS: dict[str, Format] = {
    f.name: f
    for f in (
        Format("glb", ".glb", "gltf", True, "planetbake.writers.gltf", "binary glTF"),
        Format("gltf", ".gltf", "gltf", True, "planetbake.writers.gltf", "glTF JSON + .bin"),
        Format(
            "usda", ".usda", "usd", False, "planetbake.writers.usd", "USD text layers (assets/)"
        ),
        Format(
            "usdc", ".usdc", "usd", False, "planetbake.writers.usd", "USD binary layers (assets/)"
        ),
        Format("usdz", ".usdz", "usd", False, "planetbake.writers.usd", "one USD package"),
    )
}


def names(family: Family | None = None) -> tuple[str, ...]:
    """Every format's name (or only ``family``'s), in table order."""
    return tuple(f.name for f in FORMATS.values() if family in (None, f.family))


def suffixes(family: Family) -> tuple[str, ...]:
    """The main-file suffixes of ``family``'s formats ('.glb', '.gltf')."""
    return tuple(f.suffix for f in FORMATS.values() if f.family == family)


def per_part(formats: tuple[str, ...] | list[str]) -> list[str]:
    """Those of ``formats`` written part by part too (``Format.lod_files``), in order."""
    return [name for name in formats if FORMATS[name].lod_files]


def summary() -> str:
    """'glb: binary glTF; gltf: ...' for the preset's documentation."""
    return "; ".join(f"{f.name}: {f.summary}" for f in FORMATS.values())


# Outputs beside the formats: written when their own preset section asks (not
# named in ``output.formats``), by the writer module given, registered like a
# format's (``writers.register``).
OUTPUTS: dict[str, str] = {"maps": "planetbake.writers.maps", "tiles": "planetbake.writers.tiles"}


@dataclass(frozen=True)
class MapKind:
    """One kind of map (``output.maps.kinds``): ``channels`` (1 grey, 3 RGB) of
    ``bit_depth`` bits each; summary: for the preset's documentation."""

    name: str
    channels: int
    bit_depth: int
    summary: str


MAP_KINDS: dict[str, MapKind] = {
    k.name: k
    for k in (
        MapKind("height", 1, 16, "16-bit grey, 0 the lowest and 65535 the highest altitude"),
        MapKind("normal", 3, 8, "object-space unit normals, 8-bit RGB (n / 2 + 0.5)"),
        MapKind("color", 3, 8, "the palette's colour (with a climate, the biomes'), 8-bit sRGB"),
        MapKind("biome", 1, 8, "each pixel's biome, an 8-bit index (names in the manifest)"),
    )
}


@dataclass(frozen=True)
class Projection:
    """How directions become pixels (``output.maps.projection``).

    faces: the suffix of each image (``maps/<kind>_<face>.png``; "" for one
    image, ``maps/<kind>.png``); aspect: width over height (``size`` is the
    width); max_size: the largest ``size`` (a bound on the pixels a preset can
    ask for: 16384 x 8192 equirect, 6 x 4096 x 4096 cube, 134 M and 101 M pixels).
    """

    name: str
    faces: tuple[str, ...]
    aspect: int
    max_size: int
    summary: str


PROJECTIONS: dict[str, Projection] = {
    p.name: p
    for p in (
        Projection(
            "equirect",
            ("",),
            2,
            16384,
            "one 2:1 image per kind, longitude 0 at the left edge, east to the right, north up",
        ),
        Projection(
            "cube",
            ("px", "nx", "py", "ny", "pz", "nz"),
            1,
            4096,
            "six square faces per kind in the glTF/OpenGL cube-map convention",
        ),
    )
}


def map_files(kind: str, projection: str) -> list[str]:
    """The files of one map kind: ``maps/<kind>.png`` or ``maps/<kind>_<face>.png``."""
    return [
        f"maps/{kind}_{face}.png" if face else f"maps/{kind}.png"
        for face in PROJECTIONS[projection].faces
    ]


# The hex tiles (``output.tiles``): the Goldberg dual of the level-n icosphere, one
# tile per icosphere vertex, 10 * 4^n + 2 of them. Level 7 (163,842 tiles; tiles.json
# about 60 MB) is the largest a preset can ask for.
TILES_MAX_LEVEL = 7
TILE_STYLES: dict[str, str] = {
    "flat": "each tile a fan on the displaced surface (its centre and corners at their altitudes)",
    "thick": "each tile a prism whose top is flat at its mean altitude (the terraced hex look)",
}
TILES_JSON = "tiles.json"


def tiles_files(formats: tuple[str, ...] | list[str]) -> list[str]:
    """The files of ``output.tiles`` for a bake of ``formats``: tiles.json, tiles.glb,
    and with USD formats tiles.usda (usda) and tiles.usdc (usdc or usdz: one layer)."""
    usd = [".usda" if f == "usda" else ".usdc" for f in formats if FORMATS[f].family == "usd"]
    return [TILES_JSON, "tiles.glb", *(f"tiles{s}" for s in sorted(set(usd)))]
