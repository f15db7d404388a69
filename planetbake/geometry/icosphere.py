"""Icospheres: an icosahedron recursively subdivided with a shared-midpoint cache.

Level n has V = 10 * 4**n + 2 vertices and F = 20 * 4**n faces. Each level keeps
the previous level's vertices first and in order, bit for bit, and appends the
new edge midpoints after them: so a coarser level's vertices appear unchanged
in every finer level and LODs deformed by the same function nest without cracks.

The midpoints are numbered in the order of their edges (lo, hi), lo < hi; one
kernel pass per level (``_native/src/geometry.c::pb_split``) finds the edges
without sorting (see ``subdivide``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .mesh import normalize

_PHI = (1.0 + math.sqrt(5.0)) / 2.0  # sqrt: IEEE fixes its bits, pow(5, 0.5) is libm's

# The 12 icosahedron corners (before normalisation) and its 20 faces, wound
# counter-clockwise seen from outside.
_ICO_VERTICES = np.array(
    [
        [-1, _PHI, 0], [1, _PHI, 0], [-1, -_PHI, 0], [1, -_PHI, 0],
        [0, -1, _PHI], [0, 1, _PHI], [0, -1, -_PHI], [0, 1, -_PHI],
        [_PHI, 0, -1], [_PHI, 0, 1], [-_PHI, 0, -1], [-_PHI, 0, 1],
    ],
    dtype=np.float64,
)  # fmt: skip
_ICO_FACES = np.array(
    [
        [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
        [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
        [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
        [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
    ],
    dtype=np.int64,
)  # fmt: skip

# Level 14 has 2.7e9 vertices, still uint32 indices; level 15 would overflow
# them (and needs terabytes anyway).
MAX_LEVEL = 14


@dataclass(frozen=True, eq=False)
class Icosphere:
    """One subdivision level of the unit icosphere.

    vertices: (V, 3) float64 on the unit sphere.
    faces:    (F, 3) int64, counter-clockwise seen from outside.
    level:    subdivision level n.
    """

    vertices: np.ndarray
    faces: np.ndarray
    level: int


def icosahedron() -> Icosphere:
    """Level 0: the 12-vertex, 20-face icosahedron on the unit sphere."""
    return Icosphere(normalize(_ICO_VERTICES), _ICO_FACES.copy(), 0)


def subdivide(sphere: Icosphere) -> Icosphere:
    """Split every triangle into four, sharing each edge midpoint.

    Edge k, in the order of (lo, hi) with lo < hi, gets midpoint V + k:
    normalize(v[lo] + v[hi]). Existing vertices are copied unchanged. Face
    (a, b, c) becomes (a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca).
    Linear time: no sort, a few passes over the faces.
    """
    from .._native import geometry as kernels

    f = np.ascontiguousarray(sphere.faces, dtype=np.int64)
    v = np.ascontiguousarray(sphere.vertices, dtype=np.float64)
    vertices, faces = kernels.split(v, f)
    return Icosphere(vertices, faces, sphere.level + 1)


def icosphere_levels(levels: list[int] | tuple[int, ...]) -> dict[int, Icosphere]:
    """The icospheres for every level in ``levels``, each derived from the last.

    One pass of subdivision up to ``max(levels)``; the coarser ones fall out
    on the way, so a LOD chain costs no more than its most detailed level.
    """
    wanted = sorted(set(int(n) for n in levels))
    if not wanted or wanted[0] < 0 or wanted[-1] > MAX_LEVEL:
        raise ValueError(f"icosphere levels must lie in 0..{MAX_LEVEL}, got {levels}")
    out: dict[int, Icosphere] = {}
    sphere = icosahedron()
    for n in range(wanted[-1] + 1):
        if n > 0:
            sphere = subdivide(sphere)
        if n in wanted:
            out[n] = sphere
    return out


def icosphere(level: int) -> Icosphere:
    """The unit icosphere of subdivision ``level`` (0 = icosahedron)."""
    return icosphere_levels([level])[level]


def counts(level: int) -> tuple[int, int]:
    """(vertices, faces) of an indexed icosphere at ``level``."""
    return 10 * 4**level + 2, 20 * 4**level


def locate(dirs: np.ndarray, level: int) -> np.ndarray:
    """The face (n,) int64 of the level-``level`` icosphere each direction points into.

    dirs: (n, 3) directions (any length but 0). Descends the subdivision from
    the icosahedron (``_native/src/assets.c::pb_locate_faces``): face i of a level
    has children 4i .. 4i + 3 (see ``subdivide``), whose edges lie on great circles
    through the unit midpoints, so the four children tile their parent's cone
    exactly and a ray from the centre meets the face it is located in however far
    each vertex was moved along its own radius. O(n * level) work, no search over
    faces; a direction on an edge goes to one of its faces (the same one every run).
    Level 0: the face whose least edge-plane product is largest; below it the child
    whose edge planes the direction is inside of, else the middle child.
    """
    return _locate(dirs, level, False)[0]


def locate_weights(dirs: np.ndarray, level: int) -> tuple[np.ndarray, np.ndarray]:
    """``locate``'s faces (n,) and each direction's barycentric weights (n, 3) float64 on
    its face's unit corners, in the order ``faces`` lists them: d.(b x c), d.(c x a),
    d.(a x b) over their sum (the ray's point on the flat triangle; (1, 0, 0) at corner
    a up to rounding). The corners are the descent's midpoints, the very bits of the
    level's vertices."""
    face, weights = _locate(dirs, level, True)
    assert weights is not None
    return face, weights


def _locate(dirs: np.ndarray, level: int, weigh: bool) -> tuple[np.ndarray, np.ndarray | None]:
    from .._native import assets as kernels

    if not 0 <= level <= MAX_LEVEL:
        raise ValueError(f"icosphere level must lie in 0..{MAX_LEVEL}, got {level}")
    d = np.ascontiguousarray(np.asarray(dirs, dtype=np.float64).reshape(-1, 3))
    base = icosahedron()
    corners = np.ascontiguousarray(base.vertices[base.faces], dtype=np.float64)
    edges = np.ascontiguousarray(np.cross(corners, np.roll(corners, -1, axis=1)))
    face = np.empty(d.shape[0], dtype=np.int64)
    weights = np.empty((d.shape[0], 3)) if weigh else None
    kernels.locate_faces(d, edges, corners, level, face, weights)
    return face, weights
