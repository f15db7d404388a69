"""Numba kernels behind the assets' nearest-face search and Poisson dart test; imported on first use.

Both replace the dense numpy temporaries of lod.py and placement.py (a
points x faces distance matrix, a darts x 117 neighbour-cell gather) with
loops that stop early, and both give exactly the numpy formulation's results:

- ``candidate_pairs`` only prunes. It returns a superset of the triangles
  lod.nearest_faces's bounding-sphere test keeps (the test is widened by a
  relative 1e-12 so that no rounding of the squared form can drop one), and
  the exact point-to-triangle distance is still computed by numpy on the
  survivors. A triangle the test drops lies more than 1e-9 farther than some
  kept one, so which extra ones are kept does not change the nearest face.
- ``free_darts`` sums the three squared differences in the order numpy's
  einsum("ij,ij->i") sums them on x86-64 (x, z, y: see geometry/_kernels.py)
  and compares with ``<`` as placement.poisson_sphere's numpy test did.

Compiled without fastmath, bounds checked (a bad index raises IndexError).
"""

from __future__ import annotations

import numpy as np

from .._jit import jit

_OPTIONS = {"fastmath": False, "error_model": "numpy", "boundscheck": True, "nogil": True}
_WIDEN = 1.0 + 1e-12  # the squared pruning bound, widened against rounding


@jit(**_OPTIONS)
def candidate_pairs(points, centroid, reach, slack):
    """(point index (k,), triangle index (k,)) int64, by point then triangle, of every
    triangle t with |p - centroid[t]| - reach[t] <= min_c |p - c| + slack (or a little more).

    points (n, 3), centroid (m, 3), reach (m,) float64; slack >= 0 in the same units.
    """
    n = points.shape[0]
    m = centroid.shape[0]
    bound = np.empty(n)
    counts = np.zeros(n, np.int64)
    for i in range(n):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        best = np.inf
        for t in range(m):
            dx = px - centroid[t, 0]
            dy = py - centroid[t, 1]
            dz = pz - centroid[t, 2]
            d2 = dx * dx + dy * dy + dz * dz
            if d2 < best:
                best = d2
        bound[i] = np.sqrt(best) + slack
        c = 0
        for t in range(m):
            dx = px - centroid[t, 0]
            dy = py - centroid[t, 1]
            dz = pz - centroid[t, 2]
            lim = bound[i] + reach[t]
            if dx * dx + dy * dy + dz * dz <= lim * lim * _WIDEN:
                c += 1
        counts[i] = c
    pi = np.empty(counts.sum(), np.int64)
    ti = np.empty(counts.sum(), np.int64)
    k = 0
    for i in range(n):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        for t in range(m):
            dx = px - centroid[t, 0]
            dy = py - centroid[t, 1]
            dz = pz - centroid[t, 2]
            lim = bound[i] + reach[t]
            if dx * dx + dy * dy + dz * dz <= lim * lim * _WIDEN:
                pi[k] = i
                ti[k] = t
                k += 1
    return pi, ti


@jit(**_OPTIONS)
def free_darts(keys, grid, offsets, pts, q, r2, ok):
    """ok[i] = no point pts[grid[keys[i] + o]] (grid entries >= 0) lies within r of q[i].

    keys (m,) int64 grid cells of the darts q (m, 3) float64; grid (c,) int32
    point index per cell or negative; offsets (k,) int64 neighbour cells;
    r2 = r * r. Squared distances are summed x, z, y, compared with ``<``.
    """
    for i in range(q.shape[0]):
        good = True
        for o in range(offsets.shape[0]):
            j = grid[keys[i] + offsets[o]]
            if j >= 0:
                dx = pts[j, 0] - q[i, 0]
                dy = pts[j, 1] - q[i, 1]
                dz = pts[j, 2] - q[i, 2]
                if dx * dx + dz * dz + dy * dy < r2:
                    good = False
                    break
        ok[i] = good
