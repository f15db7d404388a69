"""Icosphere topology, geometry and LOD nesting, levels 0..7."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from planetbake.geometry.icosphere import MAX_LEVEL, counts, icosphere, icosphere_levels
from planetbake.geometry.mesh import flat_shade

# The module itself (a package may re-export a same-named function over it).
icosphere_module = importlib.import_module("planetbake.geometry.icosphere")

LEVELS = list(range(8))


@pytest.fixture(scope="module")
def spheres():
    """Levels 0..7 from one subdivision pass (about 0.1 s)."""
    return icosphere_levels(LEVELS)


def _area_vectors(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Cross products (b - a) x (c - a): twice the area, along the face normal."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return np.cross(b - a, c - a)


@pytest.mark.parametrize("n", LEVELS)
def test_counts_and_dtypes(spheres, n):
    s = spheres[n]
    assert s.level == n
    assert s.vertices.shape == (10 * 4**n + 2, 3)
    assert s.faces.shape == (20 * 4**n, 3)
    assert counts(n) == (s.vertices.shape[0], s.faces.shape[0])
    assert s.vertices.dtype == np.float64
    assert s.faces.dtype == np.int64
    assert s.faces.min() == 0
    assert s.faces.max() == s.vertices.shape[0] - 1
    # Every vertex is used by some face (no orphans from the midpoint cache).
    assert np.unique(s.faces).size == s.vertices.shape[0]


@pytest.mark.parametrize("n", LEVELS)
def test_closed_oriented_two_manifold(spheres, n):
    v, f = spheres[n].vertices, spheres[n].faces
    nv, nf = v.shape[0], f.shape[0]
    starts = f.reshape(-1)
    ends = np.roll(f, -1, axis=1).reshape(-1)
    assert np.all(starts != ends), "a face repeats a vertex"

    # Each directed half-edge exactly once: neighbouring faces traverse their shared
    # edge in opposite directions, i.e. the orientation is consistent.
    directed = np.sort(starts * nv + ends)
    assert np.all(np.diff(directed) > 0)
    # ... and its twin exists, so the surface has no boundary.
    twins = np.sort(ends * nv + starts)
    assert np.array_equal(twins, directed)

    # Every undirected edge in exactly two faces.
    undirected = np.minimum(starts, ends) * nv + np.maximum(starts, ends)
    _, per_edge = np.unique(undirected, return_counts=True)
    assert np.all(per_edge == 2)

    n_edges = per_edge.size
    assert n_edges == 30 * 4**n
    assert nv - n_edges + nf == 2  # Euler characteristic of the sphere


@pytest.mark.parametrize("n", LEVELS)
def test_vertices_on_unit_sphere(spheres, n):
    r = np.linalg.norm(spheres[n].vertices, axis=1)
    np.testing.assert_allclose(r, 1.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("n", LEVELS)
def test_outward_winding_and_no_degenerate_faces(spheres, n):
    v, f = spheres[n].vertices, spheres[n].faces
    cross = _area_vectors(v, f)
    centroids = v[f].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", cross, centroids) > 0), "a face winds inwards"
    area = 0.5 * np.linalg.norm(cross, axis=1)
    assert np.all(area > 0)
    # No slivers either: the geodesic subdivision keeps areas within a small ratio
    # (measured max/min about 1.3 at level 6); a broken midpoint would blow this up.
    assert area.max() / area.min() < 2.0
    # The faces tile the sphere: total area approaches 4 pi from below.
    assert area.sum() < 4 * np.pi
    assert area.sum() > 4 * np.pi * (1 - 0.4 / 4**n)


@pytest.mark.parametrize("coarse", LEVELS[:-1])
def test_lod_vertices_nest_bit_for_bit(spheres, coarse):
    vk = spheres[coarse].vertices
    for fine in LEVELS[coarse + 1 :]:
        head = spheres[fine].vertices[: vk.shape[0]]
        assert np.array_equal(head, vk)
        assert np.array_equal(head.astype(np.float32), vk.astype(np.float32))
        # Byte-level too (array_equal treats -0.0 == 0.0).
        assert head.tobytes() == vk.tobytes()


@pytest.mark.parametrize("coarse", [0, 3, 5])
def test_lod_faces_refine_coarse_faces(spheres, coarse):
    """Each coarse face splits into 4 children, the first three keep its corners."""
    fc = spheres[coarse].faces
    ff = spheres[coarse + 1].faces.reshape(-1, 4, 3)
    assert np.array_equal(ff[:, :3, 0], fc)


def test_single_level_matches_chain(spheres):
    s = icosphere(4)
    assert np.array_equal(s.vertices, spheres[4].vertices)
    assert np.array_equal(s.faces, spheres[4].faces)


def test_levels_returns_requested_only():
    out = icosphere_levels((3, 1, 3))
    assert sorted(out) == [1, 3]
    assert out[1].level == 1 and out[3].level == 3


@pytest.mark.parametrize("levels", [[-1], [MAX_LEVEL + 1], [2, 15], [], [0, -3]])
def test_levels_outside_range_rejected(levels, monkeypatch):
    assert MAX_LEVEL == 14

    def no_subdivision(sphere):
        raise AssertionError("should reject before subdividing (level 15 needs terabytes)")

    monkeypatch.setattr(icosphere_module, "subdivide", no_subdivision)
    with pytest.raises(ValueError):
        icosphere_levels(levels)


@pytest.mark.parametrize("n", [0, 2, 5])
def test_flat_shade(spheres, n):
    v, f = spheres[n].vertices, spheres[n].faces
    colors = np.random.default_rng(n).random((v.shape[0], 3))
    positions, normals, values = flat_shade(v, f, colors)
    nf = f.shape[0]
    assert positions.shape == (3 * nf, 3)
    assert normals.shape == (3 * nf, 3)
    assert values is not None and values.shape == (3 * nf, 3)
    assert np.array_equal(positions.reshape(-1, 3, 3), v[f])
    assert np.array_equal(values.reshape(-1, 3, 3), colors[f])

    per_tri = normals.reshape(-1, 3, 3)
    assert np.array_equal(per_tri[:, 0], per_tri[:, 1])
    assert np.array_equal(per_tri[:, 0], per_tri[:, 2])
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=0, atol=1e-12)

    cross = _area_vectors(v, f)
    expected = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    np.testing.assert_allclose(per_tri[:, 0], expected, rtol=0, atol=1e-12)
    # Outward: on a unit sphere a face normal points roughly along its centroid.
    centroids = v[f].mean(axis=1)
    centroids /= np.linalg.norm(centroids, axis=1, keepdims=True)
    assert np.all(np.einsum("ij,ij->i", per_tri[:, 0], centroids) > 0.9)

    p2, n2, none = flat_shade(v, f)
    assert none is None
    assert np.array_equal(p2, positions) and np.array_equal(n2, normals)
