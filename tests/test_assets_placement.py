"""Placement: blue noise on the sphere, exact surface hits, rules, poses, clouds."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from planetbake.assets.placement import (
    InstanceRules,
    instance_transforms,
    latitude_degrees,
    moisture_field,
    near_any,
    place_clouds,
    poisson_sphere,
    scatter,
    select,
    slope_degrees,
    spacing_for_count,
    surface_point,
)
from planetbake.assets.transforms import orient, random_quaternions, tangent_frame
from planetbake.geometry.icosphere import icosphere
from planetbake.geometry.mesh import normalize
from planetbake.geometry.quaternions import quat_from_frame, quat_multiply, rotate
from planetbake.layers.clouds import CloudLayer
from planetbake.layers.ground import Scatter
from planetbake.preset.model import Terrain
from planetbake.terrain.height import altitude_range, altitudes, heights, sea_altitude

SEED = 3
Y = np.array([0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def planet():
    """The default terrain on a level-5 icosphere, as the bake exports it (float32)."""
    terrain = Terrain().params()
    s = icosphere(5)
    alt = altitudes(heights(s.vertices, terrain, SEED), 1.0, terrain)
    tri = (s.vertices * alt[:, None])[s.faces].astype(np.float32)
    return SimpleNamespace(
        terrain=terrain,
        triangles=tri,
        height=lambda d: heights(d, terrain, SEED),
        sea_radius=sea_altitude(1.0, terrain),
        top=altitude_range(1.0, terrain)[1],
    )


def _min_distance(p: np.ndarray) -> float:
    d2 = np.einsum("ijk,ijk->ij", p[:, None] - p[None], p[:, None] - p[None])
    np.fill_diagonal(d2, np.inf)
    return float(np.sqrt(d2.min()))


def _barycentric(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    e1, e2, w = b - a, c - a, p - a
    d00, d01, d11 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    d20, d21 = (w * e1).sum(1), (w * e2).sum(1)
    den = d00 * d11 - d01 * d01
    v = (d11 * d20 - d01 * d21) / den
    u = (d00 * d21 - d01 * d20) / den
    return np.stack([1 - u - v, v, u], 1)


# --- blue noise -----------------------------------------------------------------


def test_poisson_spacing_unit_deterministic():
    r = spacing_for_count(1500)
    p = poisson_sphere(r, SEED)
    assert p.dtype == np.float64 and p.shape[1] == 3
    assert np.allclose(np.linalg.norm(p, axis=1), 1.0, atol=1e-12)
    assert _min_distance(p) >= r * (1 - 1e-12)
    assert abs(p.shape[0] - 1500) < 0.1 * 1500
    assert np.array_equal(p, poisson_sphere(r, SEED))
    assert not np.array_equal(p, poisson_sphere(r, SEED + 1))


def test_poisson_covers_the_sphere():
    r = spacing_for_count(1000)
    p = poisson_sphere(r, 1)
    probes = normalize(np.random.default_rng(0).normal(size=(20000, 3)))
    gap = np.sqrt(np.maximum(2.0 - 2.0 * (probes @ p.T).max(axis=1), 0.0))  # chord to nearest
    assert gap.max() < 1.5 * r  # no holes: Bridson's set is (nearly) maximal
    # Uniform over the sphere: hemispheres along every axis hold half each.
    for axis in range(3):
        assert abs((p[:, axis] > 0).mean() - 0.5) < 0.05


def test_poisson_a_few_thousand_points():
    p = poisson_sphere(spacing_for_count(5000), 1)
    assert p.shape[0] > 4500


def test_poisson_rejects_bad_spacing():
    for r in (0.0, -1.0, 2.5):
        with pytest.raises(ValueError):
            poisson_sphere(r, 0)


# --- surface hits -----------------------------------------------------------------


def test_surface_point_exact(planet):
    dirs = normalize(np.random.default_rng(5).normal(size=(3000, 3)))
    p, face, n = surface_point(planet.triangles, dirs)
    assert np.all(face >= 0)
    tri = planet.triangles[face].astype(np.float64)
    # On the face's plane, inside the face, on the ray.
    assert np.abs(np.einsum("ij,ij->i", n, p - tri[:, 0])).max() < 1e-6
    assert _barycentric(p, tri).min() > -1e-6
    assert np.abs(np.cross(p, dirs)).max() < 1e-12 and np.all(np.einsum("ij,ij->i", p, dirs) > 0)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.all(np.einsum("ij,ij->i", n, dirs) > 0.5)  # outward, terrain slopes < 60 deg


def test_surface_point_on_a_sphere_by_descent_matches_the_search(planet):
    dirs = normalize(np.random.default_rng(7).normal(size=(4000, 3)))
    searched = surface_point(planet.triangles, dirs)
    located = surface_point(planet.triangles, dirs, level=5)
    for a, b in zip(searched, located, strict=True):
        assert np.array_equal(a, b)
    # A mesh that is not the icosphere the caller names still gets exact hits:
    # every ray the located face does not confirm takes the search.
    shuffled = planet.triangles[np.random.default_rng(8).permutation(len(planet.triangles))]
    p, face, n = surface_point(shuffled, dirs, level=5)
    assert np.array_equal(p, searched[0]) and np.array_equal(n, searched[2])
    assert np.array_equal(shuffled[face], planet.triangles[searched[1]])


def test_surface_point_matches_brute_force_in_any_face_order():
    s = icosphere(2)
    alt = 1.0 + 0.1 * np.sin(5 * s.vertices[:, 0]) * np.cos(3 * s.vertices[:, 2])
    tri = (s.vertices * alt[:, None])[s.faces]
    shuffle = np.random.default_rng(1).permutation(tri.shape[0])
    tri = tri[shuffle]
    dirs = normalize(np.random.default_rng(2).normal(size=(500, 3)))
    p, face, _ = surface_point(tri, dirs)
    # Brute force: every ray against every face, barycentric test on the plane hit.
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    nrm = np.cross(e1, e2)
    t = np.einsum("fj,fj->f", nrm, a)[None] / (dirs @ nrm.T)
    hits = dirs[:, None] * t[..., None]
    w = np.stack([_barycentric(h, tri) for h in hits])
    inside = (w.min(axis=2) >= -1e-12) & (t > 0)
    assert np.all(inside[np.arange(500), face])
    assert np.allclose(p, hits[np.arange(500), face], atol=1e-12)


def test_surface_point_misses_and_overhangs():
    one = np.array([[[1.0, -0.1, -0.1], [1.0, 0.1, -0.1], [1.0, 0.0, 0.2]]])
    p, f, n = surface_point(one, np.array([[1.0, 0, 0], [-1.0, 0, 0]]))
    assert f.tolist() == [0, -1] and np.isnan(p[1]).all() and np.isnan(n[1]).all()
    assert np.allclose(p[0], [1, 0, 0])
    # Two nested spheres: the outer (farther) hit wins.
    s = icosphere(3)
    inner, outer = s.vertices[s.faces] * 0.9, s.vertices[s.faces] * 1.1
    dirs = normalize(np.random.default_rng(3).normal(size=(100, 3)))
    p, f, _ = surface_point(np.concatenate([inner, outer]), dirs)
    assert np.all(f >= inner.shape[0]) and np.all(np.linalg.norm(p, axis=1) > 1.05)


def test_surface_point_in_ray_blocks_and_within_a_budget(planet, monkeypatch):
    from planetbake.assets import placement

    dirs = normalize(np.random.default_rng(9).normal(size=(3000, 3)))
    whole = surface_point(planet.triangles, dirs)
    monkeypatch.setattr(placement, "RAY_BLOCK", 7)  # the rays' answers do not depend on the block
    for a, b in zip(whole, surface_point(planet.triangles, dirs, budget=10**9), strict=True):
        assert np.array_equal(a, b)
    # One face spanning the planet makes every face every ray's candidate: a budget
    # stops that before the tests (a reader of damaged files passes one).
    huge = np.concatenate([planet.triangles, np.array([[[2.0, 0, 0], [-1, 2, 0], [-1, -2, 0]]])])
    with pytest.raises(placement.SearchBudgetError, match="ray-triangle tests for 7 rays"):
        surface_point(huge, dirs, budget=10 * len(dirs))


# --- rules -----------------------------------------------------------------------


def _candidates(planet, n=4000, seed=SEED):
    dirs = poisson_sphere(spacing_for_count(n), seed)
    p, _, nrm = surface_point(planet.triangles, dirs)
    return dirs, p, nrm, planet.height(dirs)


def test_select_honours_every_rule_exactly(planet):
    dirs, p, nrm, h = _candidates(planet)
    moist = moisture_field(dirs, SEED)
    rules = Scatter(
        height=(0.05, 0.5), max_slope=20.0, latitude=(10.0, 60.0), moisture=(-0.1, 1.0)
    ).rules()
    idx = select(dirs, p, nrm, h, rules, np.random.default_rng(0), moisture=moist)
    assert idx.dtype == np.int64 and np.all(np.diff(idx) > 0) and idx.size > 50
    slope = slope_degrees(p, nrm)
    lat = np.abs(latitude_degrees(dirs))
    ok = (
        (h > 0.05 - 1e-12)
        & (h <= 0.5)
        & (slope <= 20.0)
        & (lat >= 10.0)
        & (lat <= 60.0)
        & (moist >= -0.1)
    )
    assert np.array_equal(idx, np.flatnonzero(ok))  # density 1: exactly the passing ones
    assert np.all(h[idx] > 0) and np.all(slope[idx] <= 20.0)


def test_nothing_under_water(planet):
    dirs, p, nrm, h = _candidates(planet)
    rules = Scatter(height=(0.0, 2.0), max_slope=90.0).rules()
    for sea in (-0.2, 0.0, 0.3):
        radius = 1.0 + sea * planet.terrain.max_deformation
        idx = select(dirs, p, nrm, h, rules, np.random.default_rng(0), sea_level=sea)
        assert idx.size and np.all(h[idx] > sea)
        idx = select(
            dirs, p, nrm, h, rules, np.random.default_rng(0), sea_level=sea, sea_radius=radius
        )
        assert np.all(np.linalg.norm(p[idx], axis=1) > radius)


def test_density_count_and_moisture_needed(planet):
    dirs, p, nrm, h = _candidates(planet)
    base = Scatter(max_slope=90.0).rules()
    every = select(dirs, p, nrm, h, base, np.random.default_rng(0))
    half = select(
        dirs, p, nrm, h, Scatter(max_slope=90.0, density=0.5).rules(), np.random.default_rng(1)
    )
    assert set(half) <= set(every)
    assert abs(half.size / every.size - 0.5) < 0.06
    ten = select(
        dirs, p, nrm, h, Scatter(max_slope=90.0, count=10).rules(), np.random.default_rng(2)
    )
    assert ten.size == 10 and set(ten) <= set(every)
    again = select(
        dirs, p, nrm, h, Scatter(max_slope=90.0, count=10).rules(), np.random.default_rng(2)
    )
    assert np.array_equal(ten, again)
    assert select(dirs, p, nrm, h, Scatter(density=0.0).rules(), np.random.default_rng(0)).size == 0
    with pytest.raises(ValueError, match="moisture"):
        select(dirs, p, nrm, h, Scatter(moisture=(0.0, 1.0)).rules(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="latitude"):
        Scatter(latitude=(50.0, 10.0))


# --- poses -------------------------------------------------------------------------


@pytest.mark.parametrize("align", ["radial", "normal"])
def test_instance_transforms(planet, align):
    dirs, p, nrm, h = _candidates(planet, 1500)
    keep = np.flatnonzero(slope_degrees(p, nrm) < 30)
    rules = InstanceRules(align=align, size=0.03)
    inst = instance_transforms(p[keep], nrm[keep], rules, np.random.default_rng(4), prototypes=3)
    assert inst.positions.dtype == np.float32 and inst.rotations.dtype == np.float32
    assert inst.scales.dtype == np.float32 and inst.prototypes.dtype == np.int32
    assert inst.count == keep.size
    q = inst.rotations.astype(np.float64)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
    up = normalize(p[keep]) if align == "radial" else nrm[keep]
    assert np.allclose(rotate(q, np.broadcast_to(Y, up.shape)), up, atol=1e-5)
    s = inst.scales.astype(np.float64)
    assert (
        np.allclose(s, s[:, :1]) and s.min() >= 0.8 * 0.03 - 1e-7 and s.max() <= 1.2 * 0.03 + 1e-7
    )
    # The base sits just under the surface point, along the instance's up.
    offset = p[keep] - inst.positions.astype(np.float64)
    depth = np.einsum("ij,ij->i", offset, up)
    slope = np.radians(slope_degrees(p[keep], nrm[keep]))
    tilt = np.tan(slope) if align == "radial" else 0.0
    expect = s[:, 0] * (rules.sink + rules.footprint * tilt)
    assert np.allclose(depth, expect, atol=1e-6) and depth.min() > 0
    assert set(np.unique(inst.prototypes)) == {0, 1, 2}
    # Random yaw: the local +X axes point every way around up.
    x = rotate(q, np.broadcast_to([1.0, 0.0, 0.0], up.shape))
    east = tangent_frame(up)
    ang = np.arctan2(np.einsum("ij,ij->i", x, np.cross(up, east)), np.einsum("ij,ij->i", x, east))
    assert np.histogram(ang, bins=4, range=(-np.pi, np.pi))[0].min() > 0.15 * up.shape[0]


def test_scatter_end_to_end(planet):
    rules = Scatter(height=(0.03, 1.0), max_slope=25.0, latitude=(0.0, 70.0)).rules()
    pose = InstanceRules(size=0.02)
    kw = dict(spacing=spacing_for_count(3000), prototypes=4, sea_radius=planet.sea_radius)
    inst = scatter(planet.triangles, planet.height, rules, pose, SEED, "trees", **kw)
    assert inst.count > 20
    d = normalize(inst.positions.astype(np.float64))
    assert np.all(planet.height(d) > 0.03 - 1e-3)
    assert np.all(np.abs(latitude_degrees(d)) <= 70.0 + 1e-3)
    # Each base is on (just under) the exported surface.
    surf, _, _ = surface_point(planet.triangles, d)
    gap = np.linalg.norm(surf, axis=1) - np.linalg.norm(inst.positions, axis=1)
    assert np.all(gap > 0) and np.all(
        gap < 0.02 * 1.2 * (0.002 + 0.05 * np.tan(np.radians(25))) + 1e-6
    )
    again = scatter(planet.triangles, planet.height, rules, pose, SEED, "trees", **kw)
    assert np.array_equal(inst.positions, again.positions)
    other = scatter(planet.triangles, planet.height, rules, pose, SEED, "rocks", **kw)
    assert not np.array_equal(inst.positions[:10], other.positions[:10])


@pytest.mark.parametrize(("n", "m", "distance"), [(400, 300, 0.1), (900, 2000, 0.03), (50, 0, 0.1)])
def test_near_any_is_brute_force(n, m, distance):
    g = np.random.default_rng(n)
    q = normalize(g.normal(size=(n, 3))) * g.uniform(0.9, 1.1, (n, 1))
    p = normalize(g.normal(size=(m, 3)))
    q[::7] = np.nan  # dropped sites are never near
    d2 = ((q[:, None] - p[None]) ** 2).sum(axis=2)
    expected = (d2 < distance * distance).any(axis=1) if m else np.zeros(n, bool)
    assert np.array_equal(near_any(q, p, distance), expected)
    assert not near_any(q, p, 0.0).any()
    # Exactly at the distance is not nearer than it (a strict bound).
    assert not near_any(np.array([[0.0, 0.0, 0.5]]), np.array([[0.0, 0.0, 0.0]]), 0.5).any()


def test_scatter_keeps_its_clearance_from_taken_instances(planet):
    rules = Scatter(height=(0.0, 2.0), max_slope=60.0).rules()
    pose = InstanceRules(size=0.02)
    kw = dict(spacing=0.05, prototypes=2, sea_radius=planet.sea_radius)
    trees = scatter(planet.triangles, planet.height, rules, pose, SEED, "trees", **kw)
    free = scatter(planet.triangles, planet.height, rules, pose, SEED, "rocks", **kw)
    taken = trees.positions.astype(np.float64)
    rocks = scatter(
        planet.triangles,
        planet.height,
        rules,
        pose,
        SEED,
        "rocks",
        taken=taken,
        clearance=0.04,
        **kw,
    )
    gap = np.sqrt(((rocks.positions[:, None] - taken[None]) ** 2).sum(axis=2)).min(axis=1)
    assert rocks.count > 20 and gap.min() >= 0.04 - 0.02 * 0.05  # (bases sink a little)
    # The sites kept are the free layer's own (upright: the same directions), less the close ones.
    theirs = normalize(free.positions.astype(np.float64))
    mine = normalize(rocks.positions.astype(np.float64))
    assert rocks.count < free.count
    assert np.abs(mine[:, None] - theirs[None]).max(axis=2).min(axis=1).max() < 1e-6


def test_clusters_gather_a_layer_into_patches(planet):
    pose = InstanceRules(size=0.02)
    kw = dict(spacing=0.03, prototypes=2, sea_radius=planet.sea_radius)
    even = Scatter(height=(0.0, 2.0), max_slope=60.0).rules()
    patchy = Scatter(height=(0.0, 2.0), max_slope=60.0, clusters=4.0).rules()
    a = scatter(planet.triangles, planet.height, even, pose, SEED, "rocks", **kw)
    b = scatter(planet.triangles, planet.height, patchy, pose, SEED, "rocks", **kw)

    def crowding(p: np.ndarray) -> float:
        """Mean count of neighbours within 0.1, per instance, over the mean density."""
        d2 = ((p[:, None] - p[None]) ** 2).sum(axis=2)
        return float((d2 < 0.01).sum(axis=1).mean() - 1) / len(p)

    assert 0.1 * a.count < b.count < 0.7 * a.count
    assert crowding(b.positions) > 1.8 * crowding(a.positions)  # gathered, not thinned evenly


def test_clouds_on_a_shell_facing_up(planet):
    params = CloudLayer(radius=1.01).cover()
    assert planet.top + 0.05 > params.radius  # the shell rises to clear the terrain
    inst = place_clouds(params, SEED, 3, planet.top, clearance=0.05)
    r = np.linalg.norm(inst.positions.astype(np.float64), axis=1)
    assert r.min() >= planet.top + 0.05 - 1e-6 and r.max() <= planet.top + 0.05 + 0.03 + 1e-6
    q = inst.rotations.astype(np.float64)
    up = normalize(inst.positions.astype(np.float64))
    assert np.allclose(rotate(q, np.broadcast_to(Y, up.shape)), up, atol=1e-5)
    # Long axes drift with the wind: within yaw_jitter of local east.
    x = rotate(q, np.broadcast_to([1.0, 0.0, 0.0], up.shape))
    assert np.all(np.einsum("ij,ij->i", x, tangent_frame(up)) >= np.cos(np.radians(25)) - 1e-5)
    # Coverage: the asked share of the candidate sites, gathered where the noise is high.
    sites = poisson_sphere(params.spacing, np.random.default_rng(0)).shape[0]
    assert abs(inst.count / sites - params.coverage) < 0.08
    again = place_clouds(params, SEED, 3, planet.top, clearance=0.05)
    assert np.array_equal(inst.rotations, again.rotations)


# --- quaternions --------------------------------------------------------------------


def test_quaternion_helpers():
    rng = np.random.default_rng(0)
    q = random_quaternions(4000, rng)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    x = rotate(q, np.broadcast_to([1.0, 0, 0], (4000, 3)))
    assert np.linalg.norm(x.mean(axis=0)) < 0.05  # uniform: rotated axes average out
    # quat_from_frame inverts rotate.
    y = rotate(q, np.broadcast_to(Y, (4000, 3)))
    q2 = quat_from_frame(x, y)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", q, q2)), 1.0, atol=1e-9)
    # Composition: (a * b) applies b first.
    a, b = q[:10], q[10:20]
    v = rng.normal(size=(10, 3))
    assert np.allclose(rotate(quat_multiply(a, b), v), rotate(a, rotate(b, v)))
    # orient: +Y to up, yaw 0 puts +X on local east, also at the poles.
    up = normalize(np.concatenate([rng.normal(size=(50, 3)), [[0, 1, 0], [0, -1, 0]]]))
    o = orient(up, np.zeros(52))
    assert np.allclose(rotate(o, np.broadcast_to(Y, up.shape)), up, atol=1e-12)
    assert np.allclose(rotate(o, np.broadcast_to([1.0, 0, 0], up.shape)), tangent_frame(up))


@pytest.mark.parametrize("level", [0, 1, 4, 8])
def test_located_faces_are_icosphere_locate_s(level):
    """geometry.icosphere.locate (the kernel) gives the numpy reference's faces, ties included."""
    from planetbake.geometry.icosphere import icosphere, locate
    from tests.references import locate as reference

    s = icosphere(min(level, 5))
    mids = normalize(s.vertices[s.faces[:, [0, 1]]].sum(axis=1))  # on edges: ties
    dirs = normalize(np.random.default_rng(level).normal(size=(5000, 3)))
    dirs = np.ascontiguousarray(np.concatenate([dirs, s.vertices, mids]))
    assert np.array_equal(locate(dirs, level), reference(dirs, level))
