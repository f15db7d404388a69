"""The tiles writer (``output.tiles``): tiles.json, tiles.glb and, with USD formats,
tiles.usda / tiles.usdc.

tiles.json (compact JSON, one line, a newline at the end; the same bytes for the
same preset and seed):

- ``format`` "planetbake-tiles", ``version`` 1, ``level``, ``style``, ``count``
  (10 * 4^level + 2), ``pentagons`` (12: ids 0..11), ``radius`` (the planet's),
  ``sea_altitude``, ``topology`` (``digest``: sha256 hex of
  ``geometry.tiles.topology_bytes``, and ``scheme``: what it hashes), ``biomes``
  (the biome names, with a climate);
- ``tiles``: one object per tile in id order: ``id``, ``centre`` (unit vector),
  ``corners`` (unit vectors, counter-clockwise seen from outside), ``neighbours``
  (neighbour k across the edge from corner k to corner k + 1; neighbour 0 the
  smallest id), ``altitude`` (the mean altitude: the height function at the
  centre and the corners, equal weights), ``land`` (true above the sea) and, with a
  climate, ``biome`` (a name).

Unit vectors are rounded to 8 decimals (about 1e-8 radii: a corner shared by three
tiles is the same numbers in each); altitudes are written as the float64 they are.
"""

from __future__ import annotations

import json

import numpy as np

from .. import __version__
from ..formats import TILES_JSON, tiles_files
from ..geometry.tiles import DIGEST_HEADER, topology_digest
from ..gltf.tiles import glb_parts
from ..parts import Parts
from ..scene import Scene, Tiles
from . import register

DECIMALS = 8
SCHEME = (
    f"sha256 of {DIGEST_HEADER.decode().strip()!r} and a newline, the tile count as uint32 LE, "
    "then per tile in id order its degree and its neighbours in edge order (uint32 LE)"
)


def record(tiles: Tiles) -> dict:
    """The manifest's ``tiles`` entry (also the head of tiles.json): level, style,
    count, pentagons, radius, sea altitude and the topology digest."""
    t = tiles.tiling
    return {
        "level": t.level,
        "style": tiles.style,
        "count": t.count,
        "pentagons": int((t.degrees == 5).sum()),
        "radius": float(tiles.radius),
        "sea_altitude": float(tiles.sea),
        "topology": {"digest": topology_digest(t.offsets, t.neighbours), "scheme": SCHEME},
    }


def tiles_json(tiles: Tiles) -> bytes:
    """tiles.json's bytes (see the module's layout)."""
    t = tiles.tiling
    centres = np.round(t.centres, DECIMALS).tolist()
    corners = np.round(t.corners, DECIMALS).tolist()
    neighbours = t.neighbours.tolist()
    bounds = t.offsets.tolist()
    altitude = tiles.altitude.tolist()
    land = tiles.land.tolist()
    names = tiles.biome_names
    biome = [names[b] for b in tiles.biome.tolist()] if tiles.biome is not None and names else None
    # One object per tile, in id order: serialising, the numbers made above in numpy.
    rows = [
        {
            "id": i,
            "centre": centres[i],
            "corners": corners[bounds[i] : bounds[i + 1]],
            "neighbours": neighbours[bounds[i] : bounds[i + 1]],
            "altitude": altitude[i],
            "land": land[i],
            **({"biome": biome[i]} if biome is not None else {}),
        }
        for i in range(t.count)
    ]
    head = {"format": "planetbake-tiles", "version": 1, **record(tiles)}
    if names is not None and tiles.biome is not None:
        head["biomes"] = list(names)
    doc = {**head, "tiles": rows}
    return json.dumps(doc, separators=(",", ":"), allow_nan=False).encode() + b"\n"


def asset(scene: Scene) -> dict:
    """tiles.glb's asset object: no target promise (plain float glTF for any target)."""
    extras = {"generator": f"planetbake {__version__}", "seed": scene.metadata.get("seed")}
    return {"version": "2.0", "generator": f"planetbake {__version__}", "extras": extras}


def _parts(scene: Scene, stem: str) -> dict[str, Parts]:
    del stem  # the files are named by formats.tiles_files
    if scene.tiles is None:
        return {}
    files = {
        TILES_JSON: Parts([tiles_json(scene.tiles)]),
        "tiles.glb": glb_parts(scene.tiles, asset(scene)),
    }
    for name in tiles_files(scene.target.formats)[2:]:
        from .usd_tiles import tiles_layer

        files[name] = Parts([tiles_layer(scene, name)])
    return files


def _bytes(scene: Scene, stem: str) -> dict[str, bytes]:
    return {name: bytes(data) for name, data in _parts(scene, stem).items()}


def _prepare(scene: Scene) -> None:
    """usd-core's modules, when USD tiles are written (writers.prepare)."""
    if scene.tiles is not None and len(tiles_files(scene.target.formats)) > 2:
        from .usd import _import_pxr

        _import_pxr()


register("tiles", _bytes, _prepare, parts=_parts)
