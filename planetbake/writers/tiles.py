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
  smallest id), ``altitude`` (the mean altitude: the surface at the centre and the
  corners, equal weights, ``pipeline._stage_tiles``), ``land`` (true above the sea) and, with a
  climate, ``biome`` (a name).

Unit vectors are rounded to 8 decimals and written at a fixed width (a space or
'-', then d.dddddddd: about 1e-8 radii, and a corner shared by three tiles is the
same text in each), ids right-aligned at the width of the largest (spaces are JSON
whitespace); altitudes are written as the float64 they are (shortest repr).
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


def fixed_units(values: np.ndarray) -> np.ndarray:
    """(n, 11) uint8: each value of [-1, 1] as JSON text of fixed width, a sign ('-', or
    a space: JSON whitespace) then d.dddddddd, rounded to 8 decimals."""
    v = np.rint(np.asarray(values, np.float64) * 1e8).astype(np.int64)
    a = np.abs(v)
    out = np.empty((len(v), 11), np.uint8)
    out[:, 0] = np.where(v < 0, ord("-"), ord(" "))
    out[:, 1] = ord("0") + a // 100_000_000
    out[:, 2] = ord(".")
    for k in range(8):  # the decimals, last first
        out[:, 10 - k] = ord("0") + (a // 10**k) % 10
    return out


def fixed_ints(values: np.ndarray, width: int) -> np.ndarray:
    """(n, width) uint8: non-negative integers right-aligned in ``width`` characters,
    led by spaces (JSON whitespace)."""
    v = np.asarray(values, np.int64)
    out = np.full((len(v), width), ord(" "), np.uint8)
    for k in range(width):
        digit = ord("0") + (v // 10**k) % 10
        keep = (v >= 10**k) | (k == 0)
        out[:, width - 1 - k] = np.where(keep, digit, ord(" "))
    return out


def _rows(cells: np.ndarray, groups: int, left: bytes, right: bytes) -> bytes:
    """Rows of ``groups`` fixed-width cells each as ``left cell,cell,... right,`` text."""
    n, width = cells.shape
    cells = cells.reshape(-1, groups, width)
    out = np.empty((len(cells), groups, width + 1), np.uint8)
    out[:, :, :width] = cells
    out[:, :, width] = ord(",")
    flat = out.reshape(len(cells), -1)
    row = np.empty((len(cells), len(left) + flat.shape[1] + len(right)), np.uint8)
    row[:, : len(left)] = np.frombuffer(left, np.uint8)
    row[:, len(left) : len(left) + flat.shape[1] - 1] = flat[:, :-1]
    row[:, len(left) + flat.shape[1] - 1 :] = np.frombuffer(right + b",", np.uint8)
    return row.tobytes()


def tiles_json(tiles: Tiles) -> bytes:
    """tiles.json's bytes (see the module's layout). The numbers are made into text in
    numpy, each of a fixed width (unit vectors 11 characters, ids as wide as the
    largest), so each tile's text is slices of a few byte strings."""
    t = tiles.tiling
    count, width = t.count, len(str(max(t.count - 1, 0)))
    centre = _rows(fixed_units(t.centres.reshape(-1)), 3, b"[", b"]")
    corner = _rows(fixed_units(t.corners.reshape(-1)), 3, b"[", b"]")
    near = _rows(fixed_ints(t.neighbours, width)[:, None, :].reshape(-1, width), 1, b"", b"")
    ids = fixed_ints(np.arange(count), width).tobytes()
    c_len, r_len, n_len = 38, 38, width + 1
    bounds = t.offsets.tolist()
    altitude = list(map(repr, tiles.altitude.tolist()))
    land = [b"true" if x else b"false" for x in tiles.land.tolist()]
    names = tiles.biome_names
    if tiles.biome is not None and names is not None:
        labels = [json.dumps(n).encode() for n in names]
        tail = [b',"biome":' + labels[b] + b"}" for b in tiles.biome.tolist()]
    else:
        tail = [b"}"] * count
    # Serialising only: each tile's text is slices of the texts made above.
    rows = [
        b'{"id":%s,"centre":%s,"corners":[%s],"neighbours":[%s],"altitude":%s,"land":%s%s'
        % (
            ids[width * i : width * (i + 1)],
            centre[c_len * i : c_len * (i + 1) - 1],
            corner[r_len * bounds[i] : r_len * bounds[i + 1] - 1],
            near[n_len * bounds[i] : n_len * bounds[i + 1] - 1],
            altitude[i].encode(),
            land[i],
            tail[i],
        )
        for i in range(count)
    ]
    head = {"format": "planetbake-tiles", "version": 1, **record(tiles)}
    if names is not None and tiles.biome is not None:
        head["biomes"] = list(names)
    text = json.dumps(head, separators=(",", ":"), allow_nan=False).encode()
    return text[:-1] + b',"tiles":[' + b",".join(rows) + b"]}\n"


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
