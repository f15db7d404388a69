"""The compiled kernels (planetbake/_native) held to simple references.

Each kernel exists once, in the C library the build backend compiles
(``pip install -e .`` in a checkout, a wheel elsewhere); these tests fail, never
skip, without it. The references (tests/references.py, and numpy's own
functions) are whole-array numpy formulations that compute the same IEEE
operations in the same order, so the bits must match; brute force over every
pair where the kernel prunes (nearest triangles), with the answer equal within
rounding; and properties where no short formulation exists (the convex hulls:
closed, outward, holding every point). The noise and fractal kernels are held
to Perlin's Java transcription and their numpy formulations in
tests/test_noise.py, the asset kernels to theirs in tests/test_asset_kernels.py.
Inputs include the awkward: NaN, infinities, -0.0, values beyond int64, block
edges, flat, collinear and repeated points.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planetbake import _native
from planetbake._native import assets as c_assets
from planetbake._native import geometry as c_geometry
from planetbake._native import hull as c_hull
from planetbake._native import hydro as c_hydro
from planetbake._native import noise as c_noise
from planetbake._native import terrain as c_terrain
from planetbake._native import tiles as c_tiles
from planetbake.assets import ASSET_KINDS, SPECIES, asset_lods
from planetbake.geometry import collider
from planetbake.geometry import icosphere as icosphere_module
from planetbake.noise.perlin import doubled
from planetbake.rng import permutation
from planetbake.terrain.palette import control_points, lookup
from tests import references as ref

ROOT = Path(__file__).resolve().parents[1]


# --- the library ----------------------------------------------------------------------


def test_the_library_is_the_package_s_own_build() -> None:
    lib = _native.library()
    assert Path(lib._name).resolve() == _native.LIBRARY  # in the package, never elsewhere
    assert _native.LIBRARY.parent == Path(_native.__file__).resolve().parent
    assert set(_native.cpu_features()) == set(_native.FEATURES)


def _noise_digest(env: dict[str, str]) -> tuple[str, str]:
    """(features, sha256 of perlin and every fractal on awkward points) in a fresh process;
    every NaN hashed as numpy's (IEEE leaves which operand's NaN propagates to the
    hardware, and vector code picks differently: see same_bits)."""
    code = (
        "import hashlib, numpy as np\n"
        "import planetbake._native as n\n"
        "from planetbake._native import noise as k\n"
        "from planetbake.noise.perlin import doubled\n"
        "from planetbake.rng import permutation\n"
        "from tests.test_native import awkward_points\n"
        "pts = awkward_points(70_001, 5); p = doubled(permutation(5, 'isa'))\n"
        "f = np.array([1.0, 2.1, 4.3]); a = np.array([1.0, 0.5, 0.25]); h = hashlib.sha256()\n"
        "for call in (lambda o: k.perlin(pts, p, o), lambda o: k.fbm(pts, p, f, a, 1.75, o),\n"
        "             lambda o: k.hetero(pts, p, f, a, -0.1, 1.75, o),\n"
        "             lambda o: k.ridged(pts, p, f, a, 1.0, 2.0, 1.75, o)):\n"
        "    o = np.empty(len(pts)); call(o); o[np.isnan(o)] = np.nan; h.update(o.tobytes())\n"
        "print(n.cpu_features()['AVX2'], h.hexdigest())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, **env},
    )
    used, digest = out.stdout.split()
    return used, digest


def test_the_avx2_noise_loop_gives_the_baseline_s_bits() -> None:
    base_used, base = _noise_digest({_native.DISABLE_ENV: "AVX2"})
    used, best = _noise_digest({_native.DISABLE_ENV: ""})
    assert base_used == "False"
    assert used == str(_native.library().pb_noise_isa(1) == 1)  # AVX2 wherever the CPU has it
    assert best == base


def test_an_unknown_cpu_feature_is_refused_by_name() -> None:
    out = subprocess.run(
        [sys.executable, "-c", "import planetbake._native as n; n.library()"],
        capture_output=True,
        text=True,
        env={**os.environ, _native.DISABLE_ENV: "AVX2,SSE9"},
    )
    assert out.returncode != 0
    assert "PLANETBAKE_DISABLE_CPU_FEATURES='AVX2,SSE9': unknown feature SSE9" in out.stderr


def test_a_missing_library_says_how_to_install_it(tmp_path: Path) -> None:
    code = (
        "import planetbake._native as n\n"
        f"n.LIBRARY = n.Path({str(tmp_path / 'absent.so')!r})\n"
        "try:\n    n.library()\nexcept n.NativeError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "compiled kernels are missing (absent.so" in out.stdout
    assert "install planetbake with pip" in out.stdout


# --- inputs ---------------------------------------------------------------------------


def awkward_points(n: int, seed: int) -> np.ndarray:
    """(n, 3) float64: mostly ordinary coordinates, some NaN, inf, -0.0, huge and lattice values."""
    g = np.random.default_rng(seed)
    pts = g.uniform(-300.0, 300.0, (n, 3))
    specials = np.array([np.nan, np.inf, -np.inf, -0.0, 0.0, 1e19, -1e19, 9.3e18, 255.0, -256.0])
    mask = g.random((n, 3)) < 0.02
    pts[mask] = g.choice(specials, mask.sum())
    lattice = g.random(n) < 0.02
    pts[lattice] = np.round(pts[lattice])  # on the lattice: zero fractions
    return pts


def same_bits(got: np.ndarray, want: np.ndarray) -> bool:
    """The same bits wherever ``want`` is a number, and NaN exactly where it is NaN.

    A NaN's sign and payload are not the arithmetic's (IEEE leaves which
    operand's NaN propagates to the implementation, and vectorised code picks
    differently); every other value, -0.0 included, must match bit for bit.
    """
    nan = np.isnan(want)
    if not np.array_equal(np.isnan(got), nan):
        return False
    return got[~nan].tobytes() == want[~nan].tobytes()


def test_noise_threads_do_not_change_bits() -> None:
    pts = awkward_points(100_003, 3)
    p = doubled(permutation(3, "threads"))
    freqs, amps = 2.0 ** np.arange(6.0), 0.5 ** np.arange(6.0)
    runs = []
    try:
        for threads in (1, 2, 3, 7):
            _native.set_num_threads(threads)
            out = np.empty(len(pts))
            c_noise.ridged(pts, p, freqs, amps, 1.0, 2.0, float(amps.sum()), out)
            runs.append(out.tobytes())
    finally:
        _native.set_num_threads(0)
    assert all(r == runs[0] for r in runs)


# --- mesh kernels (src/geometry.c) ------------------------------------------------------


def mesh(level: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A jittered icosphere: (V, 3) float64 vertices, (F, 3) int64 faces."""
    s = icosphere_module.icosphere_levels([level])[level]
    g = np.random.default_rng(seed)
    v = s.vertices * g.uniform(0.5, 1.5, (len(s.vertices), 1)) + g.normal(0, 1e-3, s.vertices.shape)
    v[:3] = v[0]  # a degenerate face or two: zero area vectors stay zero
    return np.ascontiguousarray(v), np.ascontiguousarray(s.faces)


@pytest.mark.parametrize("level", [0, 2, 5])
def test_mesh_kernels_are_the_numpy_formulas(level: int) -> None:
    v, f = mesh(level, level)
    g = np.random.default_rng(level)
    rows = g.normal(size=(len(v) + 5, 3)) * g.uniform(1e-6, 1e6, (len(v) + 5, 1))
    rows[::4] = 0.0
    rows[1::9] = -0.0
    got = np.empty(rows.shape)
    c_geometry.normalize_rows(rows, got)
    assert got.tobytes() == ref.normalize(rows).tobytes()
    got = np.empty(f.shape)
    c_geometry.face_normals_rows(v, f, got)
    assert got.tobytes() == ref.normalize(ref.area_vectors(v, f)).tobytes()
    sums = np.zeros((3, len(v), 3))
    c_geometry.vertex_normal_sums(v, f, sums)
    want = ref.vertex_normal_sums(v, f)
    assert sums.tobytes() == want.tobytes()
    fused = np.empty(v.shape)
    c_geometry.vertex_normals_rows(v, f, fused)
    assert fused.tobytes() == ref.normalize((want[0] + want[1]) + want[2]).tobytes()


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize(("kv", "kf"), [(0, 0), (3, 0), (0, 3), (4, 2)])
def test_soup_rows_are_the_gathered_rows(dtype: type, kv: int, kf: int) -> None:
    v, f = mesh(4, kv * 10 + kf)
    g = np.random.default_rng(kv + kf)
    vv, fv = g.random((len(v), kv)) * 7.3, g.random((len(f), kf)) * 1e30
    m = len(f)
    out = (
        np.empty((3 * m, 3), dtype),
        np.empty((3 * m, 3), dtype),
        np.empty((3 * m, kv + kf), dtype),
    )
    c_geometry.soup_rows(v, f, vv, fv, *out)
    corners = f.reshape(-1)
    normals = np.repeat(ref.normalize(ref.area_vectors(v, f)), 3, axis=0)
    values = np.concatenate([vv[corners], np.repeat(fv, 3, axis=0)], axis=1)
    for got, want in zip(out, (v[corners], normals, values), strict=True):
        assert got.tobytes() == want.astype(dtype).tobytes()


def test_negative_face_indices_wrap_as_numpy_indexing_does() -> None:
    v, f = mesh(2, 1)
    wrapped = np.where(f % 5 == 0, f - len(v), f)  # the same corners, some counted from the end
    got = np.empty(f.shape)
    c_geometry.face_normals_rows(v, wrapped, got)
    assert got.tobytes() == ref.normalize(ref.area_vectors(v, wrapped)).tobytes()


@pytest.mark.parametrize("bad", [-10_000, 10_000])
def test_out_of_range_faces_raise_index_error(bad: int) -> None:
    v, f = mesh(2, 2)
    f = f.copy()
    f[7, 2] = bad
    for call in (
        lambda: c_geometry.face_normals_rows(v, f, np.empty(f.shape)),
        lambda: c_geometry.vertex_normal_sums(v, f, np.zeros((3, len(v), 3))),
        lambda: c_geometry.split(v, f),
    ):
        with pytest.raises(IndexError):
            call()


def test_wrong_dtypes_and_layouts_are_refused_not_misread() -> None:
    v, f = mesh(1, 3)
    with pytest.raises(TypeError, match="float64"):
        c_geometry.face_normals_rows(v.astype(np.float32), f, np.empty(f.shape))
    with pytest.raises(ValueError, match="contiguous"):
        c_geometry.normalize_rows(np.repeat(v, 2, axis=1)[:, ::2], np.empty(v.shape))
    with pytest.raises(ValueError, match="shape"):
        c_geometry.normalize_rows(v, np.empty((len(v) - 1, 3)))
    read_only = np.empty(len(v))
    read_only.setflags(write=False)
    with pytest.raises(ValueError, match="writeable"):
        c_noise.perlin(v, doubled(permutation(0, "x")), read_only)


@pytest.mark.parametrize("level", [0, 1, 4, 6])
def test_split_is_the_sorted_subdivision(level: int) -> None:
    v, f = mesh(level, level + 11)
    want = ref.sorted_subdivide(v, f)
    got = c_geometry.split(v, f)
    assert got[0].tobytes() == want[0].tobytes()
    assert got[1].tobytes() == want[1].tobytes()


def test_split_refuses_an_open_mesh() -> None:
    with pytest.raises(ValueError, match="closed"):
        c_geometry.split(np.eye(3), np.array([[0, 1, 2]], np.int64))


# --- tile kernels (src/tiles.c) ---------------------------------------------------------


@pytest.mark.parametrize("level", [0, 1, 3, 5])
def test_tile_rings_are_the_half_edge_walk(level: int) -> None:
    s = icosphere_module.icosphere(level)
    want = ref.tile_rings(s.faces, len(s.vertices))
    got = c_tiles.tile_rings(s.faces, len(s.vertices))
    for a, b in zip(got, want, strict=True):
        assert np.array_equal(a, b)


def test_tile_rings_of_a_shuffled_mesh_are_the_walk_s_too() -> None:
    # Faces in another order and each rotated: the same rings as faces, by face index.
    s = icosphere_module.icosphere(2)
    g = np.random.default_rng(4)
    faces = np.roll(s.faces[g.permutation(len(s.faces))], 1, axis=1)
    want = ref.tile_rings(faces, len(s.vertices))
    got = c_tiles.tile_rings(faces, len(s.vertices))
    for a, b in zip(got, want, strict=True):
        assert np.array_equal(a, b)


def test_tile_rings_refuse_what_is_not_a_closed_oriented_surface() -> None:
    s = icosphere_module.icosphere(1)
    with pytest.raises(ValueError, match="one ring"):
        c_tiles.tile_rings(s.faces[1:], len(s.vertices))  # a hole
    with pytest.raises(ValueError, match="no face"):
        c_tiles.tile_rings(s.faces, len(s.vertices) + 1)  # a vertex of no face
    flipped = s.faces.copy()
    flipped[0] = flipped[0, ::-1]
    with pytest.raises(ValueError, match="one ring"):
        c_tiles.tile_rings(flipped, len(s.vertices))
    with pytest.raises(IndexError):
        c_tiles.tile_rings(s.faces, 5)


def test_soup_threads_do_not_change_bits() -> None:
    # Level 6: 81,920 faces, enough for the soup to split them over every thread count.
    v, f = mesh(6, 9)
    g = np.random.default_rng(9)
    vv, fv = g.random((len(v), 3)), g.random((len(f), 1))
    m = len(f)

    def soup() -> bytes:
        out = (np.empty((3 * m, 3), np.float32), np.empty((3 * m, 3), np.float32))
        values = np.empty((3 * m, 4), np.float32)
        c_geometry.soup_rows(v, f, vv, fv, *out, values)
        return b"".join(a.tobytes() for a in (*out, values))

    runs = []
    try:
        for threads in (1, 2, 3, 7):
            _native.set_num_threads(threads)
            runs.append(soup())
    finally:
        _native.set_num_threads(0)
    assert all(r == runs[0] for r in runs)


def _face_rows_cases() -> list[np.ndarray]:
    """Corner rows (3m, k) float32: per-face ones, and ones where one value breaks it
    (first face, last face, a NaN, -0.0 beside 0.0, which is equal)."""
    g = np.random.default_rng(3)
    out = []
    for k in (1, 3, 4):
        rows = np.repeat(g.random((5000, k), dtype=np.float32), 3, axis=0)
        out.append(rows)
        for where, value in ((0, 2.0), (-1, 2.0), (7, np.nan)):
            broken = rows.copy()
            broken[where, k - 1] = value
            out.append(broken)
        signed = rows.copy()
        signed[0::3, 0] = 0.0
        signed[1::3, 0] = -0.0
        signed[2::3, 0] = 0.0
        out.append(signed)
    return out


@pytest.mark.parametrize("case", range(15))
def test_face_rows_are_numpy_s_comparison(case: int) -> None:
    corners = _face_rows_cases()[case]
    c = corners.reshape(-1, 3, corners.shape[1])
    same = np.array_equal(c[:, 0], c[:, 1]) and np.array_equal(c[:, 0], c[:, 2])
    assert same == (case % 5 in (0, 4))  # the cases are what they say
    out = np.empty((len(c), corners.shape[1]), np.float32)
    assert c_geometry.face_rows(corners, out) is same
    if same:
        assert out.tobytes() == np.ascontiguousarray(c[:, 0]).tobytes()


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_rank_rows_are_numpy_unique(k: int) -> None:
    g = np.random.default_rng(k)
    for n in (1, 2, 5, 4096, 60_000):
        rows = g.normal(size=(40, k)).astype(np.float32)[g.integers(0, 40, n)]  # repeats
        rows[: n // 3] = g.normal(scale=1e3, size=(n // 3, k)).astype(np.float32)
        rows[rows == 0.0] = 1.0  # no -0.0 (unique_rows hands those to numpy)
        want_rows, want_rank = np.unique(rows, axis=0, return_inverse=True)
        rank, first = np.empty(n, np.int64), np.empty(n, np.int64)
        d = c_geometry.rank_rows(rows.view(np.uint32), rank, first)
        assert d == len(want_rows)
        assert np.array_equal(rank, want_rank.reshape(-1))
        assert rows[first[:d]].tobytes() == want_rows.tobytes()


def test_rank_rows_refuses_rows_wider_than_four() -> None:
    with pytest.raises(ValueError, match="1 to 4 columns"):
        c_geometry.rank_rows(
            np.zeros((3, 5), np.uint32), np.empty(3, np.int64), np.empty(3, np.int64)
        )


# --- asset kernels (src/assets.c) -------------------------------------------------------


def test_nearest_faces_refuse_a_grid_that_does_not_fit() -> None:
    from planetbake.assets.lod import face_grid

    tri = np.random.default_rng(11).normal(size=(50, 3, 3))
    grid = face_grid(tri)
    points = tri.mean(axis=1)
    face, dist = np.empty(len(points), np.int64), np.empty(len(points))
    c_assets.nearest_faces(points, *grid, 1e-9, face, dist)
    assert np.array_equal(face, np.arange(50))  # each centroid's own triangle
    with pytest.raises(IndexError):
        c_assets.nearest_faces(
            points, *grid._replace(order=grid.order + len(tri)), 1e-9, face, dist
        )


@pytest.mark.parametrize("level", [0, 1, 7])
def test_locate_faces_are_icosphere_locate(level: int) -> None:
    base = icosphere_module.icosahedron()
    corners = np.ascontiguousarray(base.vertices[base.faces])
    edges = np.ascontiguousarray(np.cross(corners, np.roll(corners, -1, axis=1)))
    s = icosphere_module.icosphere(4)
    g = np.random.default_rng(level)
    d = np.concatenate([g.normal(size=(3000, 3)), s.vertices, s.vertices[s.faces].sum(axis=1)])
    d = np.ascontiguousarray(ref.normalize(d))
    d[0] = np.nan
    got = np.empty(len(d), np.int64)
    c_assets.locate_faces(d, edges, corners, level, got)
    assert np.array_equal(got, ref.locate(d, level))
    assert 0 <= got[0] < 20 * 4**level  # a NaN direction still names a face
    weights = np.empty((len(d), 3))
    c_assets.locate_faces(d, edges, corners, level, got, weights)
    face, want = ref.locate_weights(d[1:], level)  # the corners the descent found are the
    assert np.array_equal(got[1:], face)  # level's vertices, bit for bit
    assert weights[1:].tobytes() == want.tobytes()


# --- collider kernels (src/hull.c) ------------------------------------------------------


def hull_args(p: np.ndarray) -> tuple[np.ndarray, float, int]:
    """``p`` C-contiguous float64 with the eps and first capacity collider.convex_hull uses."""
    p = np.ascontiguousarray(p, dtype=np.float64)
    extent = float(np.ptp(p, axis=0).max()) if len(p) else 0.0
    return p, collider.HULL_EPS * max(extent, 1e-30), collider._CAPACITY * len(p) + 64


def point_clouds() -> dict[str, np.ndarray]:
    """(n, 3) clouds, ordinary and degenerate: flat, collinear, repeated, on a lattice, tiny."""
    g = np.random.default_rng(41)
    sphere = g.normal(size=(600, 3))
    sphere /= np.linalg.norm(sphere, axis=1)[:, None]
    base = g.uniform(-1, 1, (200, 3)) * [1, 1, 0]
    lattice = np.stack(np.meshgrid(*[np.arange(5.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    cube = np.array([(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)], float)
    few = g.normal(size=(40, 3))
    clouds = {
        "normal": g.normal(size=(500, 3)),
        "cube": g.uniform(-3, 3, (3000, 3)),
        "sphere": sphere,  # every point on the hull: many faces
        "sphere-f32": (sphere * 7.0).astype(np.float32).astype(np.float64),
        "far-offset": g.normal(size=(300, 3)) * 1e-3 + 1e6,  # rounding in every plane
        "flat": base,
        "pyramid": np.concatenate([base, [[0.0, 0.0, 1.0]]]),  # a coplanar base and an apex
        "collinear": np.outer(g.uniform(-1, 1, 50), [1.0, 2.0, 3.0]),
        "one-point": np.repeat([[1.0, 2.0, 3.0]], 30, axis=0),
        "repeated": g.permutation(np.repeat(few, 4, axis=0)),
        "lattice": lattice,  # coplanar faces, collinear edges, ties in every extreme
        "cube-27": cube,
        "cube-27-twice": np.concatenate([cube, cube[::-1]]),
        "cone-with-centre": np.concatenate([np.zeros((1, 3)), sphere[sphere[:, 2] > 0.8]]),
        "signed-zeros": np.where(g.random((60, 3)) < 0.3, -0.0, g.normal(size=(60, 3))),
        "tetrahedron": np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float),
        "flat-four": np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float),
    }
    for n in range(7):
        clouds[f"tiny-{n}"] = g.normal(size=(n, 3))
    return clouds


def assert_closed(p: np.ndarray, faces: np.ndarray) -> None:
    """``faces`` (k, 3) into ``p`` (n, 3) close a surface of sphere's topology: each face
    three distinct points, every directed edge once with its twin once (closed,
    consistently wound), Euler's V - E + F = 2."""
    assert faces.dtype == np.int64 and faces.ndim == 2 and faces.shape[1] == 3 and len(faces) >= 4
    assert ((faces >= 0) & (faces < len(p))).all()
    assert (faces[:, 0] != faces[:, 1]).all() and (faces[:, 1] != faces[:, 2]).all()
    assert (faces[:, 2] != faces[:, 0]).all()
    edges = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    directed = {tuple(e) for e in edges.tolist()}
    assert len(directed) == len(edges), "a directed edge twice"
    assert all((b, a) in directed for a, b in directed), "an edge without its twin"
    assert len(np.unique(faces)) - len(edges) // 2 + len(faces) == 2


def assert_hull(p: np.ndarray, faces: np.ndarray, eps: float) -> None:
    """``faces`` close a surface (assert_closed) that no point of p lies more than eps
    (plus rounding) above: the convex hull with collider.convex_hull's tolerance."""
    assert_closed(p, faces)
    a = p[faces]
    n = np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0])
    n /= np.sqrt((n * n).sum(axis=1))[:, None]
    height = p @ n.T - (n * a[:, 0]).sum(axis=1)[None, :]
    scale = float(np.abs(p).max()) + 1.0
    assert height.max() <= eps + 1e-9 * scale, "a point outside the hull"


FLAT = {"flat", "collinear", "one-point", "flat-four", "tiny-0", "tiny-1", "tiny-2", "tiny-3"}


@pytest.mark.parametrize("name", sorted(point_clouds()))
def test_hull_faces_are_a_convex_hull(name: str) -> None:
    p, eps, capacity = hull_args(point_clouds()[name])
    faces = c_hull.hull_faces(p, eps, capacity)
    if name in FLAT:  # with convex_hull's eps the degenerate clouds give no hull
        assert len(faces) == 0
        return
    assert_hull(p, faces, eps)
    for e in (1e-3, 0.0):  # other tolerances: still a closed surface, or none when flat
        other = c_hull.hull_faces(p, e, capacity)
        if len(other):
            assert_closed(p, other)


def test_hull_faces_on_many_small_clouds() -> None:
    # Hundreds of small clouds, half of them snapped to a coarse grid (ties in every
    # extreme, coplanar and collinear points, duplicates), half near a sphere.
    g = np.random.default_rng(47)
    hulls = 0
    for k in range(400):
        n = int(g.integers(4, 80))
        p = g.normal(size=(n, 3))
        if k % 2:
            p = np.round(p * 2.0) / 2.0
        else:
            p /= np.linalg.norm(p, axis=1)[:, None] + g.uniform(0, 1e-6, (n, 1))
        p, eps, capacity = hull_args(p)
        faces = c_hull.hull_faces(p, eps, capacity)
        if len(faces):
            assert_hull(p, faces, eps)
            hulls += 1
    assert hulls > 350


@pytest.mark.parametrize("name", ["normal", "sphere", "lattice", "pyramid", "tiny-5"])
def test_hull_capacity_paths(name: str) -> None:
    # A negative capacity is ValueError, one below the first tetrahedron's 4 faces
    # IndexError; a capacity that runs out gives an empty array (the caller retries),
    # and one that suffices gives the hull the full capacity gives.
    p, eps, capacity = hull_args(point_clouds()[name])
    full = c_hull.hull_faces(p, eps, capacity)
    with pytest.raises(ValueError, match="negative"):
        c_hull.hull_faces(p, eps, -1)
    for cap in (0, 3):
        with pytest.raises(IndexError):
            c_hull.hull_faces(p, eps, cap)
    seen = set()
    for cap in [4, 5, 8, 13, 21, 34, 55, 89, 144, capacity]:
        faces = c_hull.hull_faces(p, eps, cap)
        assert len(faces) == 0 or faces.tobytes() == full.tobytes(), cap
        seen.add(bool(len(faces)))
    assert seen == {False, True} or len(full) <= 8  # both paths taken where the hull is big


def test_hull_faces_refuse_what_they_cannot_read() -> None:
    p = np.random.default_rng(3).normal(size=(20, 3))
    with pytest.raises(TypeError, match="float64"):
        c_hull.hull_faces(p.astype(np.float32), 1e-7, 400)
    with pytest.raises(ValueError, match="contiguous"):
        c_hull.hull_faces(np.asfortranarray(p), 1e-7, 400)
    with pytest.raises(ValueError, match="shape"):
        c_hull.hull_faces(p[:, :2].copy(), 1e-7, 400)


def triangle_sets() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(points (n, 3), triangles (m, 3, 3)): ordinary, degenerate, points on corners,
    edges and planes, the empty cases."""
    g = np.random.default_rng(43)
    tri = g.normal(size=(150, 3, 3))
    tri[::10, 1] = tri[::10, 0]  # an edge of no length
    tri[1::10] = tri[1::10, :1]  # a triangle that is a point
    tri[2::10, 2] = 0.5 * (tri[2::10, 0] + tri[2::10, 1])  # collinear corners
    tri[3::10] = tri[4::10]  # the same triangle twice
    corners = tri.reshape(-1, 3)
    mids = 0.5 * (tri[:, 0] + tri[:, 1])
    inside = tri.mean(axis=1)
    pts = np.concatenate([g.normal(size=(2000, 3)) * 2.0, corners, mids, inside, -inside])
    pts[::17] = np.where(pts[::17] == 0.0, -0.0, pts[::17])
    sets = {
        "mixed": (pts, tri),
        "one-triangle": (g.normal(size=(300, 3)), tri[5:6].copy()),
        "one-point": (g.normal(size=(1, 3)), tri),
        "far": (g.normal(size=(200, 3)) * 1e4, tri),
        "no-points": (np.zeros((0, 3)), tri),
        "nothing": (np.zeros((0, 3)), np.zeros((0, 3, 3))),
        "no-triangles": (g.normal(size=(5, 3)), np.zeros((0, 3, 3))),
    }
    return sets


@pytest.mark.parametrize("name", sorted(triangle_sets()))
def test_nearest_distances_are_the_brute_force_nearest(name: str) -> None:
    pts, tri = triangle_sets()[name]
    if name == "no-triangles":
        with pytest.raises(IndexError):
            c_hull.nearest_distances(pts, tri)
        return
    got = c_hull.nearest_distances(pts, tri)
    assert got.shape == (len(pts),) and got.dtype == np.float64
    if len(pts) and len(tri):
        assert np.allclose(got, ref.nearest_distances(pts, tri), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("m", [1, 7, 16, 17, 150, 1000])
def test_nearest_distances_are_the_nearest_of_all_triangles(m: int) -> None:
    # The group and triangle spheres skip only what cannot be nearer: the answer is
    # every point's distance to its nearest triangle, for group counts with and
    # without a partial last group; near every corner and far away.
    g = np.random.default_rng(m)
    tri = np.cumsum(g.normal(size=(m, 3, 3)) * 0.2, axis=0)  # a strip: neighbours near
    pts = np.concatenate([g.normal(size=(500, 3)) * 2.0, tri.reshape(-1, 3)[: 3 * m : 5] + 1e-3])
    got = c_hull.nearest_distances(pts, tri)
    assert np.allclose(got, ref.nearest_distances(pts, tri), rtol=1e-9, atol=1e-12)


PROTOTYPES = sorted({*ASSET_KINDS, *SPECIES})


@pytest.mark.parametrize("kind", PROTOTYPES)
def test_hull_kernels_on_prototype_meshes(kind: str) -> None:
    # What collider.hull_mesh passes: every prototype's unique corners (coplanar and
    # collinear ones galore), then the hull's grid samples against its triangles.
    for seed in (1, 2):
        mesh = asset_lods(kind, seed, seed % 3)[0]
        tri = mesh.triangles().astype(np.float64)
        p, eps, capacity = hull_args(np.unique(tri.reshape(-1, 3), axis=0))
        faces = c_hull.hull_faces(p, eps, capacity)
        # A corner the quickhull counted inside (within eps of a face) is not asked
        # again when that face goes: test_colliders' bound for asset hulls, 1e-5 of the size.
        assert_hull(p, faces, 1e-5 * float(np.abs(p).max()))
        samples, _ = collider.grid_samples(p[faces], collider.HULL_GRID)
        samples = np.ascontiguousarray(samples[::7])
        got = c_hull.nearest_distances(samples, tri)
        assert np.allclose(got, ref.nearest_distances(samples, tri), rtol=1e-9, atol=1e-12)


def test_nearest_distances_threads_do_not_change_bits() -> None:
    # Enough point-triangle pairs for every thread count to split the points.
    g = np.random.default_rng(5)
    tri = g.normal(size=(300, 3, 3))
    pts = g.normal(size=(4_001, 3))
    runs = []
    try:
        for threads in (1, 2, 3, 7):
            _native.set_num_threads(threads)
            runs.append(c_hull.nearest_distances(pts, tri).tobytes())
    finally:
        _native.set_num_threads(0)
    assert all(r == runs[0] for r in runs)


def _gap_inputs(level: int, width: int, seed: int, awkward: bool = False):  # type: ignore[no-untyped-def]
    sphere = icosphere_module.icosphere_levels([level])[level]
    g = np.random.default_rng(seed)
    altitude = 1.0 + 0.1 * g.standard_normal(len(sphere.vertices))
    if awkward:  # float32 halfway points: the rounding of the samples decides the bits
        pick = g.random(len(altitude)) < 0.3
        altitude[pick] = 1.0 + (2 * g.integers(0, 1 << 20, pick.sum()) + 1) * 2.0**-24
    coarse = max(0, level - 2)
    group = np.arange(len(sphere.faces)) >> (2 * (level - coarse))
    groups = 20 * 4**coarse
    # Planes that face their group's rays (as a proxy's do), tilted at random; the
    # first always counts, the others may be sides (offset <= 0) or padding (inf).
    centre = np.zeros((groups, 3))
    np.add.at(centre, group, sphere.vertices[sphere.faces].mean(axis=1))
    centre /= np.linalg.norm(centre, axis=1)[:, None]
    normals = centre[:, None, :] + 0.3 * g.standard_normal((groups, width, 3))
    normals /= np.linalg.norm(normals, axis=2)[:, :, None]
    offsets = g.uniform(0.8, 1.2, (groups, width))
    if width > 1:
        offsets[:, 1:][g.random((groups, width - 1)) < 0.2] = -1.0
        offsets[:, 1:][g.random((groups, width - 1)) < 0.2] = np.inf
        offsets[:, 1:][g.random((groups, width - 1)) < 0.02] = 0.0  # through the centre
    return (
        np.ascontiguousarray(sphere.vertices, dtype=np.float64),
        altitude,
        np.ascontiguousarray(sphere.faces, dtype=np.int64),
        np.ascontiguousarray(group, dtype=np.int64),
        np.ascontiguousarray(normals),
        np.ascontiguousarray(offsets),
    )


@pytest.mark.parametrize(
    ("level", "width", "awkward"), [(2, 1, False), (3, 4, True), (4, 7, False)]
)
def test_radial_gap_is_the_array_formulation(level: int, width: int, awkward: bool) -> None:
    # Vertex counts 10 * 4**k + 2 end mid-vector: the C loops' tails are where GCC 12
    # at -O3 once dropped the float32 rounding of the samples.
    args = _gap_inputs(level, width, seed=level, awkward=awkward)
    got = c_hull.radial_gap_max(*args)
    assert np.float64(got).tobytes() == np.float64(ref.radial_gap_max(*args)).tobytes()


def test_radial_gap_is_the_array_formulation_sample_by_sample() -> None:
    # The maximum hides most samples: on 400 icosahedra (12 vertices, 20 faces) each
    # run's maximum is a different sample, so a difference in any sample's last bit
    # (an operand order, a lost rounding) shows in some run.
    for seed in range(400):
        args = _gap_inputs(0, 1 + seed % 3, seed=seed, awkward=bool(seed % 2))
        want = np.float64(ref.radial_gap_max(*args)).tobytes()
        assert np.float64(c_hull.radial_gap_max(*args)).tobytes() == want, seed


def test_radial_gap_refuses_an_index_out_of_range() -> None:
    unit, altitude, faces, group, normals, offsets = _gap_inputs(2, 1, seed=3)
    bad = group.copy()
    bad[-1] = len(offsets)
    with pytest.raises(IndexError):
        c_hull.radial_gap_max(unit, altitude, faces, bad, normals, offsets)


def _hull_planes(seed: int, n_points: int = 3_001):  # type: ignore[no-untyped-def]
    """A hull's unit planes and points inside it (a few NaN and on-plane ones)."""
    g = np.random.default_rng(seed)
    p, eps, capacity = hull_args(g.normal(size=(200, 3)))
    a = p[c_hull.hull_faces(p, eps, capacity)]
    n = np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0])
    n = np.ascontiguousarray(ref.normalize(n))
    h = n[:, 0] * a[:, 0, 0] + n[:, 1] * a[:, 0, 1] + n[:, 2] * a[:, 0, 2]
    inside = g.normal(size=(n_points, 3)) * 0.3
    inside[:5] = a[:5, 0]  # on the boundary: a gap of 0 or -0
    inside[5, 1] = np.nan
    slack = g.random(n_points) * 1e-3
    return inside, slack, n, h


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_plane_gaps_are_the_array_formulation(seed: int) -> None:
    points, slack, normals, offsets = _hull_planes(seed)
    got = c_hull.plane_gaps(points, slack, normals, offsets)
    want = ref.plane_gaps(points, slack, normals, offsets)
    assert np.isnan(got[5]) and not np.isnan(np.delete(got, 5)).any()
    assert np.delete(got, 5).tobytes() == np.delete(want, 5).tobytes()


def test_plane_gaps_refuse_points_and_no_planes() -> None:
    points, slack, normals, offsets = _hull_planes(4, 10)
    with pytest.raises(IndexError):
        c_hull.plane_gaps(points, slack, normals[:0], offsets[:0])
    assert len(c_hull.plane_gaps(points[:0], slack[:0], normals, offsets)) == 0


# --- the colour look-up (src/terrain.c) -------------------------------------------------


def _palette_case(seed: int) -> tuple:
    """A random blended colour table and altitudes (awkward ones: on every knot, below and
    above the table, NaN; tables whose faded edges meet, so two knots coincide)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 10))
    colors = rng.random((n, 3))
    weights = np.ones(n) if seed % 3 == 0 else rng.random(n) + 0.01
    blend = (1.0, 0.5, float(rng.random()) + 1e-3)[seed % 3]
    xs, ys = control_points(colors, weights, blend)
    low, high = 0.9, 1.1
    m = int(rng.integers(1, 3000))
    altitude = low - 0.05 + rng.random(m) * 0.3
    on_knots = rng.integers(0, len(xs), m // 3)
    altitude[: len(on_knots)] = low + xs[on_knots] * (high - low)
    altitude[rng.integers(0, m, m // 50)] = np.nan
    return altitude, low, high, xs, ys, colors, weights, blend


@pytest.mark.parametrize("seed", range(24))
def test_palette_rows_are_numpy_interp(seed: int) -> None:
    altitude, low, high, xs, ys, colors, weights, blend = _palette_case(seed)
    if seed % 3 == 0:
        assert np.any(np.diff(xs) == 0.0)  # the table with coinciding knots is exercised
    want = lookup((altitude - low) / (high - low), colors, weights, blend)
    out = np.empty((len(altitude), 3))
    c_terrain.palette_rows(altitude, low, high, xs, ys, out)
    assert out.tobytes() == want.tobytes()


def test_palette_rows_refuse_a_table_of_one_knot() -> None:
    with pytest.raises(IndexError):
        c_terrain.palette_rows(
            np.zeros(3), 0.0, 1.0, np.zeros(1), np.zeros((1, 3)), np.empty((3, 3))
        )


def test_palette_threads_do_not_change_bits() -> None:
    # 7 * 65,536 rows: enough for the look-up to split them over every thread count.
    altitude, low, high, xs, ys, colors, weights, blend = _palette_case(5)
    altitude = np.resize(altitude, 7 << 16)
    want = lookup((altitude - low) / (high - low), colors, weights, blend)
    out = np.empty((len(altitude), 3))
    try:
        for threads in (1, 2, 3, 7):
            _native.set_num_threads(threads)
            out[:] = 0.0
            c_terrain.palette_rows(altitude, low, high, xs, ys, out)
            assert out.tobytes() == want.tobytes(), threads
    finally:
        _native.set_num_threads(0)


# --- the mesh graph (hydro.c) ---------------------------------------------------------


@pytest.mark.parametrize("level", [0, 1, 3, 5])
def test_adjacency_is_the_sorted_half_edges(level: int) -> None:
    sphere = icosphere_module.icosphere(level)
    faces = sphere.faces.astype(np.int64)
    off, nb = c_hydro.adjacency(faces, len(sphere.vertices))
    want_off, want_nb = ref.adjacency(faces, len(sphere.vertices))
    assert off.tobytes() == want_off.tobytes() and nb.tobytes() == want_nb.tobytes()
    assert set(np.diff(off).tolist()) == ({5, 6} if level else {5})  # 12 five-neighbour corners


def test_adjacency_refuses_what_is_no_closed_mesh() -> None:
    faces = icosphere_module.icosphere(1).faces.astype(np.int64)
    with pytest.raises(ValueError, match="closed 2-manifold"):
        c_hydro.adjacency(np.concatenate([faces, faces[:1]]), 42)  # a face twice
    with pytest.raises(IndexError):
        c_hydro.adjacency(faces, 41)  # a vertex beyond the count
    with pytest.raises(TypeError):
        c_hydro.adjacency(faces.astype(np.int32), 42)


def _graph_case(seed: int, level: int = 3):  # type: ignore[no-untyped-def]
    sphere = icosphere_module.icosphere(level)
    unit = np.ascontiguousarray(sphere.vertices, np.float64)
    off, nb = c_hydro.adjacency(sphere.faces.astype(np.int64), len(unit))
    rng = np.random.default_rng(seed)
    source = (rng.random(len(unit)) < (0.02, 0.3, 0.0, 1.0)[seed % 4]).astype(np.uint8)
    height = rng.random(len(unit))
    height[rng.integers(0, len(unit), 20)] = height[0]  # level steps: no rise
    wind = rng.normal(size=(len(unit), 3))
    wind[rng.integers(0, len(unit), 10)] = 0.0
    return unit, off, nb, source, wind, height


@pytest.mark.parametrize("seed", range(12))
def test_dijkstra_is_the_heap_reference(seed: int) -> None:
    unit, off, nb, source, wind, height = _graph_case(seed)
    upwind, uphill = (0.0, 0.0) if seed < 4 else (3.0, 0.0) if seed < 8 else (2.0, 5.0)
    w = wind if upwind else None
    h = height if uphill else None
    dist = np.empty(len(unit))
    c_hydro.dijkstra(off, nb, unit, source, w, h, upwind, uphill, dist)
    want = ref.graph_distances(off, nb, unit, source, w, h, upwind, uphill)
    assert dist.tobytes() == want.tobytes()
    if not source.any():
        assert np.isinf(dist).all()
    else:
        assert (dist[source == 1] == 0).all() and np.isfinite(dist).all()


def test_dijkstra_refuses_what_it_cannot_read() -> None:
    unit, off, nb, source, wind, height = _graph_case(1, level=1)
    dist = np.empty(len(unit))
    with pytest.raises(ValueError, match="shape"):
        c_hydro.dijkstra(off, nb, unit, source[:-1], None, None, 0.0, 0.0, dist)
    with pytest.raises(TypeError):
        c_hydro.dijkstra(off, nb, unit, source.astype(bool), None, None, 0.0, 0.0, dist)
    bad = nb.copy()
    bad[3] = len(unit)
    with pytest.raises(IndexError):
        c_hydro.dijkstra(off, bad, unit, source, None, None, 0.0, 0.0, dist)
    with pytest.raises(ValueError, match="offsets"):
        c_hydro.dijkstra(off[::-1].copy(), nb, unit, source, None, None, 0.0, 0.0, dist)


def _flood_case(seed: int, level: int = 3):  # type: ignore[no-untyped-def]
    """A sphere with pits, flats and a sea: (unit, faces, offsets, neighbours, h, sea)."""
    sphere = icosphere_module.icosphere(level)
    unit = np.ascontiguousarray(sphere.vertices, np.float64)
    faces = sphere.faces.astype(np.int64)
    off, nb = c_hydro.adjacency(faces, len(unit))
    rng = np.random.default_rng(seed)
    h = 1.0 + 0.05 * rng.random(len(unit)) + 0.05 * unit[:, 0]
    h[rng.integers(0, len(unit), 40)] = 1.02  # flats: equal heights
    sea = h < (1.0, 1.01, 1.03, 0.0)[seed % 4]  # the last: no sea
    return unit, faces, off, nb, h, sea


def _state(off, nb, h, sea):  # type: ignore[no-untyped-def]
    if sea.any():
        return c_hydro.shore(off, nb, sea.astype(np.uint8))
    state = np.zeros(len(h), np.uint8)
    state[int(np.argmin(h))] = 1
    return state


@pytest.mark.parametrize("level", [1, 3])
def test_graph_lengths_areas_and_shore_are_the_numpy_formulas(level: int) -> None:
    unit, faces, off, nb, h, sea = _flood_case(1, level)
    assert (
        c_hydro.edge_lengths(off, nb, unit).tobytes() == ref.edge_lengths(off, nb, unit).tobytes()
    )
    areas = c_hydro.vertex_areas(unit, faces)
    assert areas.tobytes() == ref.vertex_areas(unit, faces).tobytes()
    assert 0.9 * 4 * np.pi < areas.sum() < 4 * np.pi  # flat faces, inside the sphere
    got = c_hydro.shore(off, nb, sea.astype(np.uint8))
    assert got.tobytes() == ref.shore(off, nb, sea).tobytes()


@pytest.mark.parametrize("seed", range(8))
def test_priority_flood_receivers_and_accumulation_are_the_references(seed: int) -> None:
    unit, faces, off, nb, h, sea = _flood_case(seed)
    state = _state(off, nb, h, sea)
    n = len(h)
    W, parent, order = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64)
    count = c_hydro.priority_flood(off, nb, h, state, W, parent, order)
    want_W, want_parent, want_order = ref.priority_flood(off, nb, h, state)
    assert count == len(want_order) == n - int((state == 2).sum())
    assert W.tobytes() == want_W.tobytes() and parent.tobytes() == want_parent.tobytes()
    assert order[:count].tobytes() == want_order.tobytes()
    # The flood's promises: never below the ground, non-decreasing as taken, parents first.
    assert (W >= h).all() and (np.diff(W[order[:count]]) >= 0).all()
    rank = np.full(n, -1)
    rank[order[:count]] = np.arange(count)
    inner = parent >= 0
    assert (rank[parent[inner]] < rank[inner]).all()
    recv, length = np.empty(n, np.int64), np.empty(n)
    c_hydro.receivers(off, nb, unit, W, parent, recv, length)
    want_recv, want_length = ref.receivers(off, nb, unit, W, parent)
    assert recv.tobytes() == want_recv.tobytes() and length.tobytes() == want_length.tobytes()
    assert (rank[recv[inner]] < rank[inner]).all()  # every receiver is taken first
    weights = c_hydro.vertex_areas(unit, faces)
    acc = weights.copy()
    c_hydro.accumulate(order[:count], recv, acc)
    assert acc.tobytes() == ref.accumulate(order[:count], recv, weights).tobytes()
    outlets = state == 1
    assert abs(acc[outlets].sum() - weights[state != 2].sum()) < 1e-9  # all drains out


@pytest.mark.parametrize("m", [0.5, 0.4])
@pytest.mark.parametrize("seed", range(4))
def test_stream_power_and_thermal_are_the_references(seed: int, m: float) -> None:
    unit, faces, off, nb, h, sea = _flood_case(seed)
    state = _state(off, nb, h, sea)
    n = len(h)
    W, parent, order = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64)
    count = c_hydro.priority_flood(off, nb, h, state, W, parent, order)
    recv, length = np.empty(n, np.int64), np.empty(n)
    c_hydro.receivers(off, nb, unit, W, parent, recv, length)
    acc = c_hydro.vertex_areas(unit, faces) / (4 * np.pi)
    c_hydro.accumulate(order[:count], recv, acc)
    fixed = sea.astype(np.uint8)
    got = h.copy()
    c_hydro.stream_power(order[:count], recv, length, acc, fixed, 0.5, m, 1.0, got)
    want = ref.stream_power(order[:count], recv, length, acc, fixed, 0.5, m, 1.0, h)
    assert got.tobytes() == want.tobytes()
    assert (got <= h).all() and (got[sea] == h[sea]).all()
    assert (got[~sea] >= np.minimum(h[~sea], 1.0)).all()  # never eroded below the base
    lengths = c_hydro.edge_lengths(off, nb, unit)
    steep = got.copy()
    c_hydro.thermal(off, nb, lengths, fixed, 1.0, 0.2, 0.5, 3, steep)
    want = ref.thermal(off, nb, lengths, fixed, 1.0, 0.2, 0.5, 3, got)
    assert steep.tobytes() == want.tobytes()
    assert abs(steep.sum() - got.sum()) < 1e-9  # thermal erosion moves, never makes
    assert (steep[sea] == got[sea]).all()


def test_flood_kernels_refuse_what_they_cannot_read() -> None:
    unit, faces, off, nb, h, sea = _flood_case(0, 1)
    n = len(h)
    W, parent, order = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64)
    with pytest.raises(ValueError, match="state"):
        c_hydro.priority_flood(off, nb, h, np.full(n, 3, np.uint8), W, parent, order)
    bad = np.full(n, n, np.int64)
    with pytest.raises(IndexError):
        c_hydro.receivers(off, nb, unit, h, bad, np.empty(n, np.int64), np.empty(n))
    with pytest.raises(IndexError):
        c_hydro.accumulate(np.array([n], np.int64), np.arange(n, dtype=np.int64), np.empty(n))
    with pytest.raises(ValueError, match="shape"):
        c_hydro.stream_power(
            np.arange(n, dtype=np.int64), np.arange(n, dtype=np.int64), np.empty(n - 1), np.empty(n),
            np.zeros(n, np.uint8), 0.1, 0.5, 1.0, h.copy(),
        )  # fmt: skip


@pytest.mark.parametrize("seed", range(4))
def test_steepness_downstream_max_and_components_are_the_references(seed: int) -> None:
    unit, faces, off, nb, h, sea = _flood_case(seed)
    lengths = c_hydro.edge_lengths(off, nb, unit)
    got = c_hydro.steepness(off, nb, lengths, h, (0.05, 1.0, 3.0, 0.01)[seed])
    assert (
        got.tobytes() == ref.steepness(off, nb, lengths, h, (0.05, 1.0, 3.0, 0.01)[seed]).tobytes()
    )
    state = _state(off, nb, h, sea)
    n = len(h)
    W, parent, order = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64)
    count = c_hydro.priority_flood(off, nb, h, state, W, parent, order)
    recv, length = np.empty(n, np.int64), np.empty(n)
    c_hydro.receivers(off, nb, unit, W, parent, recv, length)
    values = np.random.default_rng(seed).random(n)
    want = ref.downstream_max(order[:count], recv, values)
    c_hydro.downstream_max(order[:count], recv, values)
    assert values.tobytes() == want.tobytes()
    assert (values[recv] <= values).all()  # never rising downstream
    wet = ((W > h) & ~sea).astype(np.uint8)  # the depressions: lakes to be
    label = c_hydro.components(off, nb, wet)
    assert label.tobytes() == ref.components(off, nb, wet).tobytes()
    assert (label >= 0).sum() == wet.sum()


def test_ribbons_lie_across_the_flow_facing_out() -> None:
    unit, faces, off, nb, h, sea = _flood_case(2)
    n = len(h)
    state = _state(off, nb, h, sea)
    W, parent, order = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64)
    c_hydro.priority_flood(off, nb, h, state, W, parent, order)
    recv, length = np.empty(n, np.int64), np.empty(n)
    c_hydro.receivers(off, nb, unit, W, parent, recv, length)
    river = (recv != np.arange(n)) & ~sea
    seg = np.flatnonzero(river)
    donor = np.full(n, -1, np.int64)
    width = np.full(n, 0.01)
    positions, normals = c_hydro.ribbons(seg, recv, donor, river.astype(np.uint8), unit, W, width)
    assert positions.shape == normals.shape == (6 * len(seg), 3)
    tri = positions.reshape(-1, 3, 3).astype(np.float64)
    centre = tri.mean(axis=1)
    up = centre / np.linalg.norm(centre, axis=1)[:, None]
    facing = (normals.reshape(-1, 3, 3)[:, 0] * up).sum(axis=1)
    assert (facing > 0.5).all()  # counter-clockwise seen from outside, about level
    # Each segment's first corner pair is its own cross-section: width apart, centred on it.
    a, b = tri[0::2, 0], tri[0::2, 1]
    assert np.allclose(np.linalg.norm(a - b, axis=1), 0.01, rtol=1e-5)
    assert np.allclose((a + b) / 2, unit[seg] * W[seg][:, None], atol=1e-6)
    with pytest.raises(IndexError):
        c_hydro.ribbons(seg, recv, np.full(n, n, np.int64), river.astype(np.uint8), unit, W, width)
