"""The asset kernels (``src/assets.c``): the nearest face of each point (assets/lod.py),
the Poisson darts on the sphere (assets/placement.py::poisson_sphere), the icosphere face
under a direction (placement's surface hits) and flat-shaded soups (assets/_common.py).

Three-term dot products are summed x, z, y (``src/pb.h``); every kernel gives the bits
of the numpy formulation it replaced, which tests/test_asset_kernels.py keeps as the
reference."""

from __future__ import annotations

import numpy as np

from . import I64, INT, D, P, bind, threads
from ._arrays import address, check

# rows below which a second thread costs more than it saves (a row is a few hundred ns)
_ROWS_PER_THREAD = 1 << 14

SIGNATURES = {
    "pb_admit_darts": (
        (P, I64, P, I64, P, I64, P, I64, I64, D, D, I64, I64, P, P),
        I64,
    ),
    "pb_flat_soup": ((P, I64, D, P, P, P), I64),
    "pb_locate_faces": ((P, I64, P, P, I64, P, P, INT), INT),
    "pb_nearest_faces": ((P, I64, P, P, I64, P, P, D, P, P, P, D, P, P), INT),
    "pb_throw_darts": (
        (P, I64, I64, P, P, P, I64, P, I64, P, I64, D, D, I64, I64, P, P),
        INT,
    ),
}
_lib = bind(SIGNATURES)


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
    """face[i], dist[i]: the triangle of tri (m, 3, 3) nearest points[i] (n, 3) and its
    distance (lod.closest_on_triangles), least distance first, then lower index.

    Only the triangles lod's bounding-sphere test keeps for the point (|p - c_t| -
    reach[t] <= the least |p - c| + slack, the squared form widened by a relative
    1e-12 against rounding) are measured, found through a grid of the centroids
    (m, 3): cells of ``size`` from corner ``lo`` (3,), ``dims`` (3,) int64 cells per
    axis, the triangles of cell c being order[start[c]:start[c + 1]]. reach (m,):
    each triangle's farthest corner from its centroid. A point with no candidate
    (NaN input) gets face -1.
    """
    n, m = points.shape[0], tri.shape[0]
    dims = np.ascontiguousarray(dims, dtype=np.int64)
    cells = int(np.prod(dims)) if dims.shape == (3,) else -1
    order_ok = order.shape == (m,) and (m == 0 or 0 <= int(order.min()) <= int(order.max()) < m)
    if cells < 1 or start.shape != (cells + 1,) or not order_ok:
        raise IndexError("nearest faces: the centroid grid does not fit the triangles")
    if start[0] != 0 or start[-1] != m or np.any(start[1:] < start[:-1]):
        raise IndexError("nearest faces: the centroid grid does not fit the triangles")
    status = _lib.pb_nearest_faces(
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
    """One round of placement.poisson_sphere's darts, lazily: for each active point
    p[i] (t, 3) the darts j < k in order, q = unit(cos(theta[i, j]) p[i] +
    sin(theta[i, j]) (cos(psi[i, j]) e1 + sin(psi[i, j]) e2)) with e1 =
    branching.perpendicular(p[i]) and e2 = p[i] x e1, until one is free: no point of
    pts (count, 3) in the grid cells ``offsets`` around its own (int32 grid of
    rows, -1 empty; cells of ``cell`` from -1 with ``pad`` and ``dim`` per axis)
    lies within squared distance ``r2``. chosen[i] (t,) int64 = that j (or -1),
    picks[i] (t, 3) = that dart."""
    t, k = psi.shape if psi.ndim == 2 else (-1, -1)
    status = _lib.pb_throw_darts(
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
    """placement.poisson_sphere's admit: add the free darts q (m, 3) to pts from row
    ``count`` and to the grid; returns how many were added (their rows count..).

    Of darts sharing a cell the first is a candidate; a candidate is dropped if an
    earlier candidate lies within r (squared distance summed x, z, y, compared with
    <), dropped or not. keys (m,) int64 and new (m,) bool are scratch. The grid is
    written in numpy's order: candidates entered as -2 - i, then cleared to -1,
    then the survivors' rows."""
    m = q.shape[0]
    added = _lib.pb_admit_darts(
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
    d: np.ndarray,
    edges: np.ndarray,
    corners: np.ndarray,
    level: int,
    face: np.ndarray,
    weights: np.ndarray | None = None,
) -> None:
    """geometry.icosphere.locate: face[i] (n,) int64, the face of the level-``level``
    icosphere that direction d[i] (n, 3) points into, by locate's arithmetic; with
    ``weights`` (n, 3) float64, also d[i]'s barycentric weights on that face's corners
    (a, b, c as the icosphere's faces list them): d.(b x c), d.(c x a), d.(a x b) over
    their sum, each product as the descent's side tests take it. The rows split over the
    process's threads.

    edges (20, 3, 3): np.cross of each icosahedron face's corners ``corners`` (20,
    3, 3) with the next corner (a x b, b x c, c x a). Level 0: the face whose least
    edge-plane product is largest (min's and argmax's NaN and tie rules). Each
    level then splits the face at its unit edge midpoints and keeps the child whose
    edge planes d is inside of, as numpy's argmax picks it (first of the largest, a
    NaN first), the middle child when no side is positive."""
    n = d.shape[0]
    status = _lib.pb_locate_faces(
        address(d, np.float64, "d", (n, 3)),
        n,
        address(edges, np.float64, "edges", (20, 3, 3)),
        address(corners, np.float64, "corners", (20, 3, 3)),
        int(level),
        address(face, np.int64, "face", (n,), out=True),
        None if weights is None else address(weights, np.float64, "weights", (n, 3), out=True),
        max(1, min(threads(), n // _ROWS_PER_THREAD)),
    )
    check(status, "locate faces")


def flat_soup(
    tri: np.ndarray, area: float, keep: np.ndarray, positions: np.ndarray, normals: np.ndarray
) -> int:
    """_common.soup_from_triangles's geometry: how many triangles of tri (m, 3, 3)
    float64 it keeps (keep (m,) bool), their float32 corners in positions (3 m, 3)
    float32 and their unit face normals per corner in normals (3 m, 3) float32, the
    kept ones first.

    A triangle is kept when its float32-rounded corners are finite and its doubled
    area exceeds ``area`` (_common.DEGENERATE_AREA) times the squared diagonal of
    the finite corners' box."""
    m = tri.shape[0]
    count = _lib.pb_flat_soup(
        address(tri, np.float64, "tri", (m, 3, 3)),
        m,
        float(area),
        address(keep, np.bool_, "keep", (m,), out=True),
        address(positions, np.float32, "positions", (3 * m, 3), out=True),
        address(normals, np.float32, "normals", (3 * m, 3), out=True),
    )
    check(int(count), "flat soup")
    return int(count)
