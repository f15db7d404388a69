"""The asset kernels of ``kernels.c``, with assets/_kernels.py's functions and arguments."""

from __future__ import annotations

import numpy as np

from . import lib
from ._arrays import address, check


def nearest_faces(
    points: np.ndarray,
    tri: np.ndarray,
    centroid: np.ndarray,
    reach: np.ndarray,
    lo: np.ndarray,
    size: float,
    dims: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    slack: float,
    face: np.ndarray,
    dist: np.ndarray,
) -> None:
    """face[i], dist[i]: the triangle of tri (m, 3, 3) nearest points[i] (n, 3), as
    assets/_kernels.py::nearest_faces (the centroid grid: lo (3,), size, dims (3,),
    start (cells + 1,), order (m,))."""
    n, m = points.shape[0], tri.shape[0]
    dims = np.ascontiguousarray(dims, dtype=np.int64)
    cells = int(np.prod(dims)) if dims.shape == (3,) else -1
    order_ok = order.shape == (m,) and (m == 0 or 0 <= int(order.min()) <= int(order.max()) < m)
    if cells < 1 or start.shape != (cells + 1,) or not order_ok:
        raise IndexError("nearest faces: the centroid grid does not fit the triangles")
    if start[0] != 0 or start[-1] != m or np.any(start[1:] < start[:-1]):
        raise IndexError("nearest faces: the centroid grid does not fit the triangles")
    status = lib().pb_nearest_faces(
        address(points, np.float64, "points", (n, 3)),
        n,
        address(tri, np.float64, "tri", (m, 3, 3)),
        address(centroid, np.float64, "centroid", (m, 3)),
        m,
        address(reach, np.float64, "reach", (m,)),
        address(lo, np.float64, "lo", (3,)),
        float(size),
        address(dims, np.int64, "dims", (3,)),
        address(start, np.int64, "start", (cells + 1,)),
        address(order, np.int64, "order", (m,)),
        float(slack),
        address(face, np.int64, "face", (n,), out=True),
        address(dist, np.float64, "dist", (n,), out=True),
    )
    if status == -3:
        raise ValueError("nearest faces: the grid's cell size must be positive")
    check(status, "nearest faces")


def throw_darts(
    p: np.ndarray,
    psi: np.ndarray,
    theta: np.ndarray,
    grid: np.ndarray,
    offsets: np.ndarray,
    pts: np.ndarray,
    r2: float,
    cell: float,
    pad: int,
    dim: int,
    chosen: np.ndarray,
    picks: np.ndarray,
) -> None:
    """assets/_kernels.py::throw_darts: chosen[i] the first free dart j of point p[i], picks[i] it."""
    t, k = psi.shape if psi.ndim == 2 else (-1, -1)
    status = lib().pb_throw_darts(
        address(p, np.float64, "p", (t, 3)),
        t,
        k,
        address(psi, np.float64, "psi", (t, k)),
        address(theta, np.float64, "theta", (t, k)),
        address(grid, np.int32, "grid", (None,)),
        grid.shape[0],
        address(offsets, np.int64, "offsets", (None,)),
        offsets.shape[0],
        address(pts, np.float64, "pts", (None, 3)),
        pts.shape[0],
        float(r2),
        float(cell),
        int(pad),
        int(dim),
        address(chosen, np.int64, "chosen", (t,), out=True),
        address(picks, np.float64, "picks", (t, 3), out=True),
    )
    check(status, "throw darts")


def admit_darts(
    q: np.ndarray,
    grid: np.ndarray,
    offsets: np.ndarray,
    pts: np.ndarray,
    count: int,
    r2: float,
    cell: float,
    pad: int,
    dim: int,
    keys: np.ndarray,
    new: np.ndarray,
) -> int:
    """assets/_kernels.py::admit_darts: darts q (m, 3) into pts from row ``count``; how many."""
    m = q.shape[0]
    added = lib().pb_admit_darts(
        address(q, np.float64, "q", (m, 3)),
        m,
        address(grid, np.int32, "grid", (None,), out=True),
        grid.shape[0],
        address(offsets, np.int64, "offsets", (None,)),
        offsets.shape[0],
        address(pts, np.float64, "pts", (None, 3), out=True),
        pts.shape[0],
        int(count),
        float(r2),
        float(cell),
        int(pad),
        int(dim),
        address(keys, np.int64, "keys", (m,), out=True),
        address(new, np.bool_, "new", (m,), out=True),
    )
    check(int(added), "admit darts")
    return int(added)


def locate_faces(
    d: np.ndarray, edges: np.ndarray, corners: np.ndarray, level: int, face: np.ndarray
) -> None:
    """assets/_kernels.py::locate_faces: face[i] the level-``level`` face d[i] points into."""
    n = d.shape[0]
    status = lib().pb_locate_faces(
        address(d, np.float64, "d", (n, 3)),
        n,
        address(edges, np.float64, "edges", (20, 3, 3)),
        address(corners, np.float64, "corners", (20, 3, 3)),
        int(level),
        address(face, np.int64, "face", (n,), out=True),
    )
    check(status, "locate faces")


def flat_soup(
    tri: np.ndarray, area: float, keep: np.ndarray, positions: np.ndarray, normals: np.ndarray
) -> int:
    """assets/_kernels.py::flat_soup: how many triangles of tri (m, 3, 3) are kept, and their rows."""
    m = tri.shape[0]
    count = lib().pb_flat_soup(
        address(tri, np.float64, "tri", (m, 3, 3)),
        m,
        float(area),
        address(keep, np.bool_, "keep", (m,), out=True),
        address(positions, np.float32, "positions", (3 * m, 3), out=True),
        address(normals, np.float32, "normals", (3 * m, 3), out=True),
    )
    check(int(count), "flat soup")
    return int(count)
