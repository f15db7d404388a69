"""Hex tiles: the Goldberg dual of the level-n icosphere.

Tile i is icosphere vertex i (stable across versions and radii, since the levels
are prefix-nested: the 12 pentagons are ids 0..11, the icosahedron's corners, and
every other tile is a hexagon); 10 * 4^n + 2 tiles. Its centre is the unit vertex.
Its corners are the normalised centroids of the faces around the vertex, counter-
clockwise seen from outside (``_native/src/tiles.c::pb_tile_rings``). Edge k joins
corner k and corner k + 1 (cyclically), and neighbour k is the tile across edge k.
Each ring starts at the tile's neighbour of the smallest id: neighbour 0 is the
smallest.

The topology digest is sha256 of a versioned canonical byte string
(``topology_bytes``): ``planetbake-tiles-1\\n``, the tile count as uint32 LE, then
per tile in id order its degree and its neighbours in edge order, each uint32 LE.
Two tilings with the same digest have the same ids and the same adjacency.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from .icosphere import Icosphere
from .mesh import normalize

DIGEST_HEADER = b"planetbake-tiles-1\n"


@dataclass(frozen=True, eq=False)
class Tiling:
    """The dual of an icosphere.

    centres: (T, 3) float64 unit vectors, tile i at row i; offsets: (T + 1,) int64,
    tile i's corners and neighbours at rows offsets[i] .. offsets[i + 1] of
    ``corners`` and ``neighbours``; corners: (3F, 3) float64 unit vectors, counter-
    clockwise seen from outside; neighbours: (3F,) int64, the tile across edge k
    (corner k to corner k + 1); level: the icosphere's.
    """

    centres: np.ndarray
    offsets: np.ndarray
    corners: np.ndarray
    neighbours: np.ndarray
    level: int

    @property
    def count(self) -> int:
        return int(self.centres.shape[0])

    @property
    def degrees(self) -> np.ndarray:
        """(T,) int64: each tile's number of corners (5 or 6)."""
        return np.diff(self.offsets)

    @property
    def owner(self) -> np.ndarray:
        """(3F,) int64: the tile of each corner row."""
        return np.repeat(np.arange(self.count, dtype=np.int64), self.degrees)

    @property
    def following(self) -> np.ndarray:
        """(3F,) int64: the row of corner k + 1 (cyclically) of each corner row k."""
        rows = np.arange(self.offsets[-1], dtype=np.int64) + 1
        ends = self.offsets[1:] - 1
        rows[ends] = self.offsets[:-1]
        return rows


def goldberg(sphere: Icosphere) -> Tiling:
    """The Goldberg dual of ``sphere`` (see the module's conventions)."""
    from .._native import tiles as kernels

    nv = int(sphere.vertices.shape[0])
    offsets, ring, neighbours = kernels.tile_rings(sphere.faces, nv)
    v, f = sphere.vertices, sphere.faces
    centroids = normalize(v[f[:, 0]] + v[f[:, 1]] + v[f[:, 2]])
    return Tiling(v, offsets, centroids[ring], neighbours, sphere.level)


def topology_bytes(offsets: np.ndarray, neighbours: np.ndarray) -> bytes:
    """The digest's canonical bytes: header, tile count, then per tile its degree and
    neighbours in edge order (uint32 little-endian)."""
    count = len(offsets) - 1
    degrees = np.diff(offsets)
    rows = np.empty(count + len(neighbours), np.uint32)
    starts = offsets[:-1] + np.arange(count)  # each tile's degree, then its neighbours
    rows[starts] = degrees
    mask = np.ones(len(rows), bool)
    mask[starts] = False
    rows[mask] = neighbours
    return DIGEST_HEADER + np.uint32(count).astype("<u4").tobytes() + rows.astype("<u4").tobytes()


def topology_digest(offsets: np.ndarray, neighbours: np.ndarray) -> str:
    """sha256 hex of ``topology_bytes``."""
    return hashlib.sha256(topology_bytes(offsets, neighbours)).hexdigest()


def corner_sums(tiling: Tiling, values: np.ndarray) -> np.ndarray:
    """(T,) float64: each tile's sum of ``values`` (3F,) over its corner rows, added in
    edge order (a fixed order of IEEE additions, whatever numpy's reductions do)."""
    degrees = tiling.degrees
    out = np.zeros(tiling.count)
    for k in range(int(degrees.max())):  # 5 or 6 passes, each over every tile
        has = degrees > k
        out[has] += values[tiling.offsets[:-1][has] + k]
    return out


def tile_mesh(
    tiling: Tiling, centre_r: np.ndarray, corner_r: np.ndarray, base: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions (n, 3) float64, triangles (m, 3) int64, vertex_tile (n,) int64) of the
    tiles: each tile its centre at radius centre_r (T,) and its corners at corner_r
    (3F,) (the corner rows' radii), a fan of triangles (centre, corner k, corner k + 1);
    with ``base`` also a wall under each edge down to that radius (two triangles),
    which makes each tile a prism (its bottom left open: it is never seen). Every
    triangle is counter-clockwise seen from outside; vertices are tile-major (centre,
    top corners, then bottom corners)."""
    count, rows = tiling.count, int(tiling.offsets[-1])
    degrees, owner, nxt = tiling.degrees, tiling.owner, tiling.following
    walls = base is not None
    per = 2 if walls else 1
    start = tiling.offsets[:-1] * per + np.arange(count, dtype=np.int64)  # the centre's row
    local = np.arange(rows, dtype=np.int64) - tiling.offsets[:-1][owner]
    top = start[owner] + 1 + local
    n = count + per * rows
    positions = np.zeros((n, 3))
    positions[start] = tiling.centres * centre_r[:, None]
    positions[top] = tiling.corners * corner_r[:, None]
    vertex_tile = np.zeros(n, np.int64)
    vertex_tile[start] = np.arange(count)
    vertex_tile[top] = owner
    top_next = top[nxt]
    fan = np.stack([start[owner], top, top_next], axis=1)
    if not walls:
        return positions, fan, vertex_tile
    bottom = top + degrees[owner]
    positions[bottom] = tiling.corners * base
    vertex_tile[bottom] = owner
    bottom_next = bottom[nxt]
    tri = np.stack(
        [fan, np.stack([top, bottom, bottom_next], 1), np.stack([top, bottom_next, top_next], 1)],
        axis=1,
    )  # (rows, 3, 3): each edge's fan triangle and its wall, tile by tile
    return positions, tri.reshape(-1, 3), vertex_tile
