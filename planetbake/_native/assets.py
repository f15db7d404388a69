"""The asset kernels of ``kernels.c``, with assets/_kernels.py's functions and arguments."""

from __future__ import annotations

import numpy as np

from . import lib
from ._arrays import address, check


def candidate_pairs(
    points: np.ndarray, centroid: np.ndarray, reach: np.ndarray, slack: float
) -> tuple[np.ndarray, np.ndarray]:
    """(point index (k,), triangle index (k,)) int64, by point then triangle, of every
    triangle t with |p - centroid[t]| - reach[t] <= min_c |p - c| + slack (widened by 1e-12).

    points (n, 3), centroid (m, 3), reach (m,) float64.
    """
    n, m = points.shape[0], centroid.shape[0]
    p = address(points, np.float64, "points", (n, 3))
    c = address(centroid, np.float64, "centroid", (m, 3))
    r = address(reach, np.float64, "reach", (m,))
    bound = np.empty(n, np.float64)
    k = lib().pb_candidate_count(p, n, c, m, r, float(slack), bound.ctypes.data)
    pi = np.empty(k, np.int64)
    ti = np.empty(k, np.int64)
    check(
        lib().pb_candidate_pairs(p, n, c, m, r, bound.ctypes.data, pi.ctypes.data, ti.ctypes.data),
        "candidates",
    )
    return pi, ti


def free_darts(
    keys: np.ndarray,
    grid: np.ndarray,
    offsets: np.ndarray,
    pts: np.ndarray,
    q: np.ndarray,
    r2: float,
    ok: np.ndarray,
) -> None:
    """ok[i] = no point pts[grid[keys[i] + o]] (grid entries >= 0) lies within r of q[i]."""
    m = q.shape[0]
    status = lib().pb_free_darts(
        address(keys, np.int64, "keys", (m,)),
        m,
        address(grid, np.int32, "grid", (None,)),
        grid.shape[0],
        address(offsets, np.int64, "offsets", (None,)),
        offsets.shape[0],
        address(pts, np.float64, "pts", (None, 3)),
        pts.shape[0],
        address(q, np.float64, "q", (m, 3)),
        float(r2),
        address(ok, np.bool_, "ok", (m,), out=True),
    )
    check(status, "free darts")
