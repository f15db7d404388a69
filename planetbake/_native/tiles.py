"""The tile kernels (``src/tiles.c``) behind geometry/tiles.py: the Goldberg dual of a
closed triangle mesh, each vertex's ring of faces and its neighbours in edge order.
Faces are (m, 3) int64, checked here."""

from __future__ import annotations

import numpy as np

from . import I64, INT, P, bind
from ._arrays import address, indices

SIGNATURES = {
    "pb_tile_rings": ((P, I64, I64, P, P, P), INT),
}
_lib = bind(SIGNATURES)


def tile_rings(faces: np.ndarray, nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(offsets (nv + 1,), ring (3m,), neighbours (3m,)) int64 of ``faces`` (m, 3),
    counter-clockwise seen from outside, of a closed oriented 2-manifold on ``nv``
    vertices: vertex v's faces ring[offsets[v]:offsets[v + 1]] counter-clockwise seen
    from outside, neighbours[k] the vertex across the dual edge from face ring[k] to
    ring[k + 1], starting at v's smallest neighbour. ValueError for a mesh that is
    not closed and oriented (a vertex without faces, or faces not one ring)."""
    f = indices(faces, nv)
    m = f.shape[0]
    address(f, np.int64, "faces", (m, 3))
    offsets = np.zeros(nv + 1, np.int64)
    ring = np.zeros(3 * m, np.int64)
    nbr = np.zeros(3 * m, np.int64)
    status = _lib.pb_tile_rings(
        f.ctypes.data,
        m,
        nv,
        address(offsets, np.int64, "offsets", (nv + 1,), out=True),
        address(ring, np.int64, "ring", (3 * m,), out=True),
        address(nbr, np.int64, "neighbours", (3 * m,), out=True),
    )
    if status == -3:
        raise ValueError("tile rings: a vertex belongs to no face")
    if status == -4:
        raise ValueError("tile rings: a vertex's faces do not close into one ring")
    if status == -2:
        raise MemoryError("tile rings")
    if status < 0:
        raise IndexError("tile rings: index out of bounds")
    return offsets, ring, nbr
