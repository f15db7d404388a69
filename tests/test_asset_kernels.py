"""The assets' numba kernels against the numpy formulations they replaced, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planetbake.assets import _kernels
from planetbake.assets.lod import closest_on_triangles, face_grid, nearest_faces


def numpy_nearest_faces(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """lod.nearest_faces as it was: the dense pruning matrix, then the exact distances."""
    centroid = tri.mean(axis=1)
    reach = np.linalg.norm(tri - centroid[:, None], axis=2).max(axis=1)
    diff = points[:, None] - centroid[None]
    dc = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    upper = dc.min(axis=1) + 1e-9
    pi, ti = np.nonzero(dc - reach[None] <= upper[:, None])
    d = closest_on_triangles(points[pi], tri[ti])
    order = np.lexsort((ti, d, pi))
    pi, ti = pi[order], ti[order]
    first = np.ones(pi.size, bool)
    first[1:] = pi[1:] != pi[:-1]
    out = np.empty(points.shape[0], dtype=np.int64)
    out[pi[first]] = ti[first]
    return out


def soup(n: int, seed: int) -> np.ndarray:
    g = np.random.default_rng(seed)
    centres = g.normal(size=(n, 1, 3))
    return centres + 0.2 * g.normal(size=(n, 3, 3))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_candidate_pairs_keep_every_pair_the_dense_test_keeps(seed: int) -> None:
    tri = soup(300, seed)
    points = np.random.default_rng(seed + 10).normal(size=(200, 3))
    centroid = tri.mean(axis=1)
    reach = np.linalg.norm(tri - centroid[:, None], axis=2).max(axis=1)
    diff = points[:, None] - centroid[None]
    dc = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    dense = set(zip(*np.nonzero(dc - reach[None] <= dc.min(axis=1)[:, None] + 1e-9), strict=True))
    pi, ti = _kernels.candidate_pairs(points, centroid, reach, 1e-9)
    got = list(zip(pi.tolist(), ti.tolist(), strict=True))
    assert got == sorted(got)  # by point, then triangle, as np.nonzero
    assert dense <= set(got)
    assert len(got) < 0.2 * points.shape[0] * tri.shape[0]  # it prunes


@pytest.mark.parametrize("seed", [0, 3])
def test_nearest_faces_equals_the_dense_search(seed: int) -> None:
    tri = soup(400, seed)
    # Centroids of the triangles themselves (ties at distance 0 across shared
    # geometry), points beside them, and a duplicate triangle (a tie by index).
    tri = np.concatenate([tri, tri[:5]])
    g = np.random.default_rng(seed)
    points = np.concatenate([tri.mean(axis=1), g.normal(size=(300, 3))])
    want = numpy_nearest_faces(points, tri)
    assert np.array_equal(nearest_faces(points, tri), want)
    grid = face_grid(tri)  # made once, queried in parts
    assert np.array_equal(np.concatenate([nearest_faces(points[:7], grid), nearest_faces(points[7:], grid)]), want)


def numpy_free(keys, grid, offsets, pts, q, r2) -> np.ndarray:
    """placement.poisson_sphere's dart test as it was (numpy, two groups of cells)."""
    ok = np.ones(q.shape[0], bool)
    alive = np.arange(q.shape[0])
    for group in (offsets[:27], offsets[27:]):
        if alive.size == 0:
            break
        idx = grid[keys[alive, None] + group[None]]
        rows, cols = np.nonzero(idx >= 0)
        diff = pts[idx[rows, cols]] - q[alive[rows]]
        ok[alive[rows[np.einsum("ij,ij->i", diff, diff) < r2]]] = False
        alive = alive[ok[alive]]
    return ok


def test_free_darts_equals_the_numpy_test() -> None:
    from planetbake.assets.placement import _OFFSETS

    g = np.random.default_rng(5)
    r = 0.05
    cell = r / math.sqrt(3.0)
    pad = 2
    dim = int(math.ceil(2.0 / cell)) + 1 + 2 * pad
    offsets = ((_OFFSETS[:, 0] * dim + _OFFSETS[:, 1]) * dim + _OFFSETS[:, 2]).astype(np.int64)

    def keys(p: np.ndarray) -> np.ndarray:
        c = np.floor((p + 1.0) / cell).astype(np.int64) + pad
        return (c[:, 0] * dim + c[:, 1]) * dim + c[:, 2]

    pts = g.normal(size=(3000, 3))
    pts /= np.linalg.norm(pts, axis=1)[:, None]
    grid = np.full(dim**3, -1, dtype=np.int32)
    k = keys(pts)
    _, first = np.unique(k, return_index=True)  # at most one point per cell
    grid[k[first]] = first.astype(np.int32)
    q = g.normal(size=(20000, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    # Darts exactly r away from a point: the boundary case '<' decides.
    q[:10] = pts[first[:10]] + np.array([r, 0.0, 0.0])
    kq = keys(q)
    ok = np.empty(q.shape[0], bool)
    _kernels.free_darts(kq, grid, offsets, pts, q, r * r, ok)
    want = numpy_free(kq, grid, offsets, pts, q, r * r)
    assert np.array_equal(ok, want)
    assert 0 < ok.sum() < ok.size  # both outcomes occur
