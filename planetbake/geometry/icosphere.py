"""Icospheres: an icosahedron recursively subdivided with a shared-midpoint cache.

Level n has V = 10 * 4**n + 2 vertices and F = 20 * 4**n faces. Each level keeps
the previous level's vertices first and in order, bit for bit, and appends the
new edge midpoints after them: so a coarser level's vertices appear unchanged
in every finer level and LODs deformed by the same function nest without cracks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mesh import normalize

_PHI = (1.0 + 5.0**0.5) / 2.0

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

# Level 14 has 2.7e9 vertices: edge keys (V^2) still fit int64 and indices
# uint32; level 15 would overflow both (and needs terabytes anyway).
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

    The midpoint cache is a sort: every undirected edge gets one key
    (min * V + max); ``np.unique`` numbers the distinct keys, and edge k's
    midpoint becomes vertex V + k. Existing vertices are copied unchanged.
    """
    v, f = sphere.vertices, sphere.faces
    n_vertices = v.shape[0]
    # Half-edges per face: (a, b), (b, c), (c, a).
    starts = f
    ends = np.roll(f, -1, axis=1)
    keys = np.minimum(starts, ends) * n_vertices + np.maximum(starts, ends)
    unique_keys, inverse = np.unique(keys.reshape(-1), return_inverse=True)
    mids = inverse.reshape(-1, 3) + n_vertices  # (F, 3): midpoints of ab, bc, ca
    lo, hi = np.divmod(unique_keys, n_vertices)
    midpoints = normalize(v[lo] + v[hi])
    vertices = np.concatenate([v, midpoints])

    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    ab, bc, ca = mids[:, 0], mids[:, 1], mids[:, 2]
    faces = np.stack(
        [
            np.stack([a, ab, ca], axis=1),
            np.stack([b, bc, ab], axis=1),
            np.stack([c, ca, bc], axis=1),
            np.stack([ab, bc, ca], axis=1),
        ],
        axis=1,
    ).reshape(-1, 3)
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
