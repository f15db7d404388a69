"""The compiled C kernels (planetbake/_native) against the numba kernels they stand in for, bit for bit.

numba stays the reference: each C kernel gets the same random inputs as its
numba twin (awkward values included: NaN, infinities, -0.0, numbers beyond
int64, block edges; flat, collinear and repeated points for the collider
hulls) and must give the same bytes. The library must be built
(``python -m planetbake._native.build``, the Makefile's install step): these
tests fail, never skip, without it.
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
from planetbake._native import noise as c_noise
from planetbake._native import terrain as c_terrain
from planetbake.assets import ASSET_KINDS, SPECIES, asset_lods
from planetbake.assets import _kernels as nb_assets
from planetbake.geometry import _hull as nb_hull
from planetbake.geometry import _kernels as nb_geometry
from planetbake.geometry import collider
from planetbake.geometry import icosphere as icosphere_module
from planetbake.noise import _kernels as nb_noise
from planetbake.noise.perlin import doubled
from planetbake.rng import permutation
from planetbake.terrain import _kernels as nb_terrain
from planetbake.terrain.palette import control_points, lookup

ROOT = Path(__file__).resolve().parents[1]


def test_the_library_is_built_and_chosen() -> None:
    assert _native.library() is not None, "run `python -m planetbake._native.build`"
    assert _native.backend() == "native"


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


@pytest.mark.parametrize("n", [0, 1, 255, 256, 257, 1023, 5000, 70_001])
def test_perlin_matches_numba(n: int) -> None:
    pts = awkward_points(n, n)
    p = doubled(permutation(n, "native"))
    want, got = np.empty(n), np.empty(n)
    nb_noise.perlin(pts, p, want)
    c_noise.perlin(pts, p, got)
    assert same_bits(got, want)
    assert n == 0 or np.isfinite(want).mean() > 0.9  # mostly ordinary values compared


FRACTAL_ARGS = [
    # (octaves, frequency, lacunarity, persistence, offset, gain)
    (1, 1.0, 2.0, 0.5, 1.0, 2.0),
    (7, 1.5, 2.0, 0.5, 1.0, 2.0),
    (5, 0.37, 2.3, 0.61, 0.8, 1.7),
    (12, 3.0, 1.9, 0.45, 1.25, 3.0),
]


def _octaves(octaves, frequency, lacunarity, persistence):  # type: ignore[no-untyped-def]
    freqs = frequency * lacunarity ** np.arange(octaves, dtype=np.float64)
    amps = persistence ** np.arange(octaves, dtype=np.float64)
    return np.ascontiguousarray(freqs), np.ascontiguousarray(amps), float(amps.sum())


@pytest.mark.parametrize("args", FRACTAL_ARGS)
@pytest.mark.parametrize("n", [1, 300, 20_000])
def test_fractals_match_numba(args: tuple, n: int) -> None:
    octaves, freq, lac, pers, offset, gain = args
    pts = awkward_points(n, octaves * 7 + n) * 0.05
    p = doubled(permutation(octaves, "fractal"))
    freqs, amps, norm = _octaves(octaves, freq, lac, pers)
    calls = {
        "fbm": lambda k, out: k.fbm(pts, p, freqs, amps, norm, out),
        "hetero": lambda k, out: k.hetero(pts, p, freqs, amps, offset - 1.0, norm, out),
        "ridged": lambda k, out: k.ridged(pts, p, freqs, amps, offset, gain, 1.3 * norm, out),
    }
    for name, call in calls.items():
        want, got = np.empty(n), np.empty(n)
        call(nb_noise, want)
        call(c_noise, got)
        assert same_bits(got, want), name


def test_noise_threads_do_not_change_bits() -> None:
    pts = awkward_points(100_003, 3)
    p = doubled(permutation(3, "threads"))
    freqs, amps, norm = _octaves(6, 1.0, 2.0, 0.5)
    runs = []
    try:
        for threads in (1, 2, 3, 7):
            _native.set_num_threads(threads)
            out = np.empty(len(pts))
            c_noise.ridged(pts, p, freqs, amps, 1.0, 2.0, norm, out)
            runs.append(out.tobytes())
    finally:
        _native.set_num_threads(0)
    assert all(r == runs[0] for r in runs)


def mesh(level: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A jittered icosphere: (V, 3) float64 vertices, (F, 3) int64 faces."""
    s = icosphere_module.icosphere_levels([level])[level]
    g = np.random.default_rng(seed)
    v = s.vertices * g.uniform(0.5, 1.5, (len(s.vertices), 1)) + g.normal(0, 1e-3, s.vertices.shape)
    v[:3] = v[0]  # a degenerate face or two: zero area vectors stay zero
    return np.ascontiguousarray(v), np.ascontiguousarray(s.faces)


@pytest.mark.parametrize("level", [0, 2, 5])
def test_mesh_kernels_match_numba(level: int) -> None:
    v, f = mesh(level, level)
    g = np.random.default_rng(level)
    rows = g.normal(size=(len(v) + 5, 3)) * g.uniform(1e-6, 1e6, (len(v) + 5, 1))
    rows[::4] = 0.0
    rows[1::9] = -0.0
    for fn, args, shape in [
        ("normalize_rows", (rows,), rows.shape),
        ("face_normals_rows", (v, f), f.shape),
    ]:
        want, got = np.empty(shape), np.empty(shape)
        getattr(nb_geometry, fn)(*args, want)
        getattr(c_geometry, fn)(*args, got)
        assert got.tobytes() == want.tobytes(), fn
    want, got = np.zeros((3, len(v), 3)), np.zeros((3, len(v), 3))
    nb_geometry.vertex_normal_sums(v, f, want)
    c_geometry.vertex_normal_sums(v, f, got)
    assert got.tobytes() == want.tobytes()
    fused_nb, fused_c = np.empty(v.shape), np.empty(v.shape)
    nb_geometry.vertex_normals_rows(v, f, fused_nb)
    c_geometry.vertex_normals_rows(v, f, fused_c)
    assert fused_c.tobytes() == fused_nb.tobytes()
    # and both are the two-step formula: the sums combined, then normalised
    two_step = np.empty(v.shape)
    nb_geometry.normalize_rows((want[0] + want[1]) + want[2], two_step)
    assert fused_nb.tobytes() == two_step.tobytes()


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize(("kv", "kf"), [(0, 0), (3, 0), (0, 3), (4, 2)])
def test_soup_rows_match_numba(dtype: type, kv: int, kf: int) -> None:
    v, f = mesh(4, kv * 10 + kf)
    g = np.random.default_rng(kv + kf)
    vv, fv = g.random((len(v), kv)) * 7.3, g.random((len(f), kf)) * 1e30
    outs = []
    for k in (nb_geometry, c_geometry):
        m = len(f)
        out = (
            np.empty((3 * m, 3), dtype),
            np.empty((3 * m, 3), dtype),
            np.empty((3 * m, kv + kf), dtype),
        )
        k.soup_rows(v, f, vv, fv, *out)
        outs.append(b"".join(a.tobytes() for a in out))
    assert outs[1] == outs[0]


def test_negative_face_indices_wrap_as_numba_does() -> None:
    v, f = mesh(2, 1)
    wrapped = np.where(f % 5 == 0, f - len(v), f)  # the same corners, some counted from the end
    want, got = np.empty(f.shape), np.empty(f.shape)
    nb_geometry.face_normals_rows(v, wrapped, want)
    c_geometry.face_normals_rows(v, wrapped, got)
    assert got.tobytes() == want.tobytes()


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
def test_split_matches_numba(level: int) -> None:
    v, f = mesh(level, level + 11)
    want = icosphere_module._split_kernel(v, f)
    got = c_geometry.split(v, f)
    assert got[0].tobytes() == want[0].tobytes()
    assert got[1].tobytes() == want[1].tobytes()


def test_split_refuses_an_open_mesh() -> None:
    with pytest.raises(ValueError, match="closed"):
        c_geometry.split(np.eye(3), np.array([[0, 1, 2]], np.int64))


def _face_sets() -> dict[str, np.ndarray]:
    g = np.random.default_rng(11)
    soup = g.normal(size=(300, 1, 3)) + 0.2 * g.normal(size=(300, 3, 3))
    bad = soup.copy()
    bad[3, 1] = bad[3, 0]  # an edge of zero length
    bad[5] = bad[5, 0]  # a point
    bad[8, 2] = (bad[8, 0] + bad[8, 1]) / 2  # collinear
    bad[9, 0, 0] = np.nan
    flat = soup.copy()
    flat[..., 1] = 0.0  # every centroid in one plane: a grid one cell thick
    return {"soup": soup, "degenerate": bad, "flat": flat, "one": soup[:1]}


@pytest.mark.parametrize("name", ["soup", "degenerate", "flat", "one"])
def test_nearest_faces_match_numba(name: str) -> None:
    from planetbake.assets.lod import face_grid

    tri = _face_sets()[name]
    g = np.random.default_rng(3)
    points = np.concatenate([tri.mean(axis=1), g.normal(size=(200, 3)), 9 * g.normal(size=(20, 3))])
    grid = face_grid(tri)
    out = []
    for module in (nb_assets, c_assets):
        face, dist = np.empty(len(points), np.int64), np.empty(len(points))
        module.nearest_faces(points, *grid, 1e-9, face, dist)
        out.append((face, dist))
    assert out[1][0].tobytes() == out[0][0].tobytes()
    assert out[1][1].tobytes() == out[0][1].tobytes()
    assert (out[1][0][np.isfinite(points).all(axis=1)] >= 0).all()  # a NaN point finds none
    with pytest.raises(IndexError):
        c_assets.nearest_faces(points, *grid._replace(order=grid.order + len(tri)), 1e-9, *out[1])


def _dart_state(r: float, seed: int):  # type: ignore[no-untyped-def]
    """A poisson_sphere grid part filled: (grid, offsets, pts, cell, dim, free darts q)."""
    from planetbake.assets.placement import _OFFSETS, grid_dim

    g = np.random.default_rng(seed)
    cell, dim = r / np.sqrt(3.0), grid_dim(r)
    offsets = ((_OFFSETS[:, 0] * dim + _OFFSETS[:, 1]) * dim + _OFFSETS[:, 2]).astype(np.int64)
    grid = np.full(dim**3, -1, np.int32)
    pts = np.zeros((400, 3))
    q = g.normal(size=(600, 3))
    q /= np.linalg.norm(q, axis=1)[:, None]
    return grid, offsets, pts, cell, dim, q


def test_dart_kernels_match_numba() -> None:
    r = 0.2
    states = []
    for module in (nb_assets, c_assets):
        grid, offsets, pts, cell, dim, q = _dart_state(r, 4)
        added = module.admit_darts(
            q[:300],
            grid,
            offsets,
            pts,
            0,
            r * r,
            cell,
            2,
            dim,
            np.empty(300, np.int64),
            np.empty(300, bool),
        )
        g = np.random.default_rng(9)
        t, k = 50, 6
        p = pts[:t].copy()
        p[:5, 0] = [0.9, -0.9, 1.0, np.nextafter(0.9, 0), 0.0]  # both helpers of perpendicular
        psi, theta = g.uniform(0, 2 * np.pi, (t, k)), g.uniform(r, 2 * r, (t, k))
        chosen, picks = np.empty(t, np.int64), np.zeros((t, 3))
        module.throw_darts(
            p,
            psi,
            theta,
            grid,
            offsets,
            pts,
            r * r,
            cell,
            2,
            dim,
            chosen,
            picks,
        )
        states.append(
            (added, grid.tobytes(), pts[:added].tobytes(), chosen.tobytes(), picks.tobytes())
        )
        assert 0 < added < 300  # darts both kept and dropped
        assert (chosen >= 0).any() and (chosen < 0).any()
    assert states[0] == states[1]
    grid, offsets, pts, cell, dim, q = _dart_state(r, 4)
    with pytest.raises(IndexError):  # no room in pts
        c_assets.admit_darts(
            q,
            grid,
            offsets,
            pts[:1],
            0,
            r * r,
            cell,
            2,
            dim,
            np.empty(600, np.int64),
            np.empty(600, bool),
        )


@pytest.mark.parametrize("level", [0, 1, 7])
def test_locate_faces_match_numba(level: int) -> None:
    base = icosphere_module.icosahedron()
    corners = np.ascontiguousarray(base.vertices[base.faces])
    edges = np.ascontiguousarray(np.cross(corners, np.roll(corners, -1, axis=1)))
    s = icosphere_module.icosphere(4)
    g = np.random.default_rng(level)
    d = np.concatenate([g.normal(size=(3000, 3)), s.vertices, s.vertices[s.faces].sum(axis=1)])
    d = np.ascontiguousarray(d / np.linalg.norm(d, axis=1)[:, None])
    d[0] = np.nan  # numpy's min and argmax take the first NaN: so must both
    want, got = np.empty(len(d), np.int64), np.empty(len(d), np.int64)
    nb_assets.locate_faces(d, edges, corners, level, want)
    c_assets.locate_faces(d, edges, corners, level, got)
    assert got.tobytes() == want.tobytes()
    assert np.array_equal(got[1:], icosphere_module.locate(d[1:], level))


def test_flat_soup_matches_numba() -> None:
    g = np.random.default_rng(8)
    soup = g.normal(size=(400, 1, 3)) + 0.2 * g.normal(size=(400, 3, 3))
    odd = soup.copy()
    odd[1, 1] = odd[1, 0]  # zero area
    odd[3] = odd[3, 0] + 1e-9 * g.normal(size=(3, 3))  # below the area bound
    odd[4, 0, 1], odd[5, 2, 0], odd[6, 1, 2] = np.nan, np.inf, 1e39  # 1e39: inf in float32
    for tri in (soup, odd, 1e-20 * soup, np.full((3, 3, 3), np.nan), np.zeros((0, 3, 3))):
        tri = np.ascontiguousarray(tri)
        out = []
        for module in (nb_assets, c_assets):
            m = tri.shape[0]
            keep = np.empty(m, bool)
            positions, normals = np.zeros((3 * m, 3), np.float32), np.zeros((3 * m, 3), np.float32)
            count = module.flat_soup(tri, 1e-10, keep, positions, normals)
            out.append(
                (
                    count,
                    keep.tobytes(),
                    positions[: 3 * count].tobytes(),
                    normals[: 3 * count].tobytes(),
                )
            )
        assert out[0] == out[1]


def test_a_library_of_another_source_is_not_loaded(tmp_path: Path) -> None:
    # A changed kernels.c has another digest: the library built from the old one
    # is ignored (numba runs), and PLANETBAKE_KERNELS=native says what to do.
    code = (
        "import planetbake._native as n\n"
        "n.SOURCE = n.Path(__import__('sys').argv[1])\n"
        "print(n.library() is None, n.backend())\n"
        "import os; os.environ['PLANETBAKE_KERNELS'] = 'native'\n"
        "try:\n    n.backend()\nexcept n.NativeError as e:\n    print('refused:', e)\n"
    )
    changed = tmp_path / "kernels.c"
    changed.write_bytes(_native.SOURCE.read_bytes() + b"\n/* changed */\n")
    out = subprocess.run(
        [sys.executable, "-c", code, str(changed)],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "PYTHONPATH": str(ROOT), "PLANETBAKE_KERNELS": "auto"},
    )
    lines = out.stdout.splitlines()
    assert lines[0] == "True numba"
    assert lines[1].startswith("refused: PLANETBAKE_KERNELS=native but _kernels-")


def test_numba_backend_gives_the_same_bake_bytes() -> None:
    # The whole pipeline on each backend, a small bake with every layer: the same glb bytes.
    code = (
        "import hashlib, sys\n"
        "from planetbake.pipeline import bake\n"
        "from planetbake.preset import Preset\n"
        "from planetbake.preset.loader import with_overrides\n"
        "from planetbake.writers import write\n"
        "scene = bake(with_overrides(Preset(), lod=5))\n"
        "files = write('glb', scene, 'planet')\n"
        "print(hashlib.sha256(b''.join(files[k] for k in sorted(files))).hexdigest())\n"
    )
    digests = []
    for backend in ("native", "numba"):
        out = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "PYTHONPATH": str(ROOT), "PLANETBAKE_KERNELS": backend},
        )
        digests.append(out.stdout.strip())
    assert digests[0] == digests[1]


# --- collider kernels (geometry/_hull.py) -----------------------------------------------


def outcome(fn, *args):  # type: ignore[no-untyped-def]
    """("ok", dtype, shape, bytes) of ``fn(*args)``, or ("raise", exception type)."""
    try:
        r = fn(*args)
    except Exception as exc:  # the same exception type on both sides is the contract
        return ("raise", type(exc))
    return ("ok", str(r.dtype), r.shape, r.tobytes())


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


@pytest.mark.parametrize("name", sorted(point_clouds()))
def test_hull_faces_match_numba(name: str) -> None:
    p, eps, capacity = hull_args(point_clouds()[name])
    for e in (1e-3, 0.0, eps):
        want = outcome(nb_hull.hull_faces, p, e, capacity)
        assert outcome(c_hull.hull_faces, p, e, capacity) == want, e
    # with convex_hull's eps the degenerate clouds give no hull, the others one
    flat = {"flat", "collinear", "one-point", "flat-four", "tiny-0", "tiny-1", "tiny-2", "tiny-3"}
    assert want[0] == "ok" and (len(want[3]) == 0) == (name in flat)


def test_hull_faces_match_numba_on_many_small_clouds() -> None:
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
        want = outcome(nb_hull.hull_faces, p, eps, capacity)
        assert outcome(c_hull.hull_faces, p, eps, capacity) == want, k
        hulls += len(want[3]) > 0
    assert hulls > 350


@pytest.mark.parametrize("name", ["normal", "sphere", "lattice", "pyramid", "tiny-5"])
def test_hull_capacity_paths_match_numba(name: str) -> None:
    # Below 4 faces both raise IndexError (numba's bounds check), a negative capacity
    # ValueError; a capacity that runs out gives an empty array (the caller retries).
    p, eps, capacity = hull_args(point_clouds()[name])
    seen = set()
    for cap in [-1, 0, 3, 4, 5, 8, 13, 21, 34, 55, 89, 144, capacity]:
        want = outcome(nb_hull.hull_faces, p, eps, cap)
        assert outcome(c_hull.hull_faces, p, eps, cap) == want, cap
        seen.add(want[1] if want[0] == "raise" else bool(want[3]))
    assert seen == {ValueError, IndexError, False, True}  # every path taken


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
def test_nearest_distances_match_numba(name: str) -> None:
    pts, tri = triangle_sets()[name]
    want = outcome(nb_hull.nearest_distances, pts, tri)
    assert outcome(c_hull.nearest_distances, pts, tri) == want
    assert want[0] == ("raise" if name == "no-triangles" else "ok")


PROTOTYPES = sorted({*ASSET_KINDS, *SPECIES})


@pytest.mark.parametrize("kind", PROTOTYPES)
def test_hull_kernels_match_numba_on_prototype_meshes(kind: str) -> None:
    # What collider.hull_mesh passes: every prototype's unique corners (coplanar and
    # collinear ones galore), then the hull's grid samples against its triangles.
    for seed in (1, 2):
        mesh = asset_lods(kind, seed, seed % 3)[0]
        tri = mesh.triangles().astype(np.float64)
        p, eps, capacity = hull_args(np.unique(tri.reshape(-1, 3), axis=0))
        want = nb_hull.hull_faces(p, eps, capacity)
        got = c_hull.hull_faces(p, eps, capacity)
        assert len(want) and got.tobytes() == want.tobytes(), (kind, seed)
        samples, _ = collider.grid_samples(p[want], collider.HULL_GRID)
        samples = np.ascontiguousarray(samples)
        want_d = nb_hull.nearest_distances(samples, tri)
        assert c_hull.nearest_distances(samples, tri).tobytes() == want_d.tobytes(), (kind, seed)


def _collider_bytes(meshes, gap: float) -> bytes:  # type: ignore[no-untyped-def]
    parts = [np.float64(gap).tobytes()]
    for m in meshes:
        parts += [m.positions.tobytes(), m.normals.tobytes(), m.indices.tobytes()]
    return b"".join(parts)


def test_colliders_are_the_same_bytes_on_either_backend(monkeypatch: pytest.MonkeyPatch) -> None:
    # The call sites (collider.convex_hull, hull_mesh, planet_pieces) through kernels("hull"):
    # real prototype hulls and a planet's convex pieces, once per backend.
    sphere = icosphere_module.icosphere_levels([4])[4]
    g = np.random.default_rng(7)
    altitude = 1.0 + 0.05 * g.random(len(sphere.vertices))
    runs = []
    for backend in ("native", "numba"):
        monkeypatch.setenv(_native.ENV, backend)
        assert _native.kernels("hull").__name__.endswith(
            "_native.hull" if backend == "native" else "_hull"
        )
        out = []
        for kind in PROTOTYPES[::3]:
            hull, gap = collider.hull_mesh(asset_lods(kind, 4)[0])
            out.append(_collider_bytes([hull], gap))
        pieces, gap = collider.planet_pieces(sphere.vertices, sphere.faces, altitude, 4, 3, 1)
        out.append(_collider_bytes(pieces, gap))
        runs.append(out)
    assert runs[0] == runs[1]


def _numpy_radial_gap(unit, altitude, faces, group, normals, offsets) -> float:  # type: ignore[no-untyped-def]
    """The radial gap as whole-array numpy (what collider.py computed before the
    kernel): every LOD0 sample and its planes in (V + F, W) arrays."""
    corners = (unit * altitude[:, None]).astype(np.float32).astype(np.float64)
    owner = np.empty(len(corners), np.int64)
    owner[faces.reshape(-1)] = np.repeat(np.arange(len(faces), dtype=np.int64), 3)
    samples = np.concatenate([corners, corners[faces].mean(axis=1)])
    on = group[np.concatenate([owner, np.arange(len(faces))])]
    r = np.sqrt(np.einsum("ij,ij->i", samples, samples))
    facing = np.einsum("ikj,ij->ik", normals[on], samples / r[:, None])
    with np.errstate(divide="ignore"):
        t = np.where((facing > 0) & (offsets[on] > 0), offsets[on] / facing, np.inf)
    return float(np.abs(t.min(axis=1) - r).max())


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
def test_radial_gap_matches_numba_and_the_array_formulation(
    level: int, width: int, awkward: bool
) -> None:
    # Vertex counts 10 * 4**k + 2 end mid-vector: the C loops' tails are where GCC 12
    # at -O3 once dropped the float32 rounding of the samples.
    args = _gap_inputs(level, width, seed=level, awkward=awkward)
    want = nb_hull.radial_gap_max(*args)
    got = c_hull.radial_gap_max(*args)
    assert np.float64(got).tobytes() == np.float64(want).tobytes()
    assert np.float64(got).tobytes() == np.float64(_numpy_radial_gap(*args)).tobytes()


def test_radial_gap_refuses_an_index_out_of_range() -> None:
    unit, altitude, faces, group, normals, offsets = _gap_inputs(2, 1, seed=3)
    bad = group.copy()
    bad[-1] = len(offsets)
    for fn in (nb_hull.radial_gap_max, c_hull.radial_gap_max):
        with pytest.raises(IndexError):
            fn(unit, altitude, faces, bad, normals, offsets)


def test_radial_gap_matches_numba_sample_by_sample() -> None:
    # The maximum hides most samples: on 400 icosahedra (12 vertices, 20 faces) each
    # run's maximum is a different sample, so a difference in any sample's last bit
    # (an operand order, a lost rounding) shows in some run.
    for seed in range(400):
        args = _gap_inputs(0, 1 + seed % 3, seed=seed, awkward=bool(seed % 2))
        want = np.float64(nb_hull.radial_gap_max(*args)).tobytes()
        assert np.float64(c_hull.radial_gap_max(*args)).tobytes() == want, seed


def test_nearest_distances_threads_do_not_change_bits() -> None:
    # Enough point-triangle pairs for every thread count to split the points.
    g = np.random.default_rng(5)
    tri = g.normal(size=(300, 3, 3))
    pts = g.normal(size=(4_001, 3))
    want = nb_hull.nearest_distances(pts, tri).tobytes()
    try:
        for threads in (1, 2, 3, 7):
            _native.set_num_threads(threads)
            assert c_hull.nearest_distances(pts, tri).tobytes() == want, threads
    finally:
        _native.set_num_threads(0)


def _hull_planes(seed: int, n_points: int = 3_001):  # type: ignore[no-untyped-def]
    """A hull's unit planes and points inside it (a few NaN and on-plane ones)."""
    g = np.random.default_rng(seed)
    cloud = g.normal(size=(200, 3))
    p, eps, capacity = hull_args(cloud)
    faces = nb_hull.hull_faces(p, eps, capacity)
    a = p[faces]
    n = np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    h = np.einsum("ij,ij->i", n, a[:, 0])
    inside = g.normal(size=(n_points, 3)) * 0.3
    inside[:5] = a[:5, 0]  # on the boundary: a gap of 0 or -0
    inside[5, 1] = np.nan
    slack = g.random(n_points) * 1e-3
    return inside, slack, np.ascontiguousarray(n), h


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_plane_gaps_match_numba_and_numpy(seed: int) -> None:
    points, slack, normals, offsets = _hull_planes(seed)
    want = nb_hull.plane_gaps(points, slack, normals, offsets)
    got = c_hull.plane_gaps(points, slack, normals, offsets)
    assert same_bits(got, want)
    assert np.isnan(got[5]) and not np.isnan(np.delete(got, 5)).any()
    # numpy's (BLAS) dot products may fuse or regroup: equal within rounding.
    numpy = np.abs((offsets[None, :] - points @ normals.T).min(axis=1)) + slack
    assert np.allclose(np.delete(got, 5), np.delete(numpy, 5), rtol=0, atol=1e-12)


def test_plane_gaps_refuse_points_and_no_planes() -> None:
    points, slack, normals, offsets = _hull_planes(4, 10)
    for fn in (nb_hull.plane_gaps, c_hull.plane_gaps):
        with pytest.raises(IndexError):
            fn(points, slack, normals[:0], offsets[:0])
        assert len(fn(points[:0], slack[:0], normals, offsets)) == 0


def test_soup_threads_do_not_change_bits() -> None:
    # Level 6: 81,920 faces, enough for the soup to split them over every thread count.
    v, f = mesh(6, 9)
    g = np.random.default_rng(9)
    vv, fv = g.random((len(v), 3)), g.random((len(f), 1))
    m = len(f)

    def soup(k) -> bytes:  # type: ignore[no-untyped-def]
        out = (np.empty((3 * m, 3), np.float32), np.empty((3 * m, 3), np.float32))
        values = np.empty((3 * m, 4), np.float32)
        k.soup_rows(v, f, vv, fv, *out, values)
        return b"".join(a.tobytes() for a in (*out, values))

    want = soup(nb_geometry)
    try:
        for threads in (1, 2, 3, 7):
            _native.set_num_threads(threads)
            assert soup(c_geometry) == want, threads
    finally:
        _native.set_num_threads(0)


def _brute_nearest(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Every point against every triangle (plane inside, else the nearest edge): numpy."""
    from tests.test_colliders import _nearest

    return _nearest(points, tri)


@pytest.mark.parametrize("m", [1, 7, 16, 17, 150, 1000])
def test_nearest_distances_are_the_nearest_of_all_triangles(m: int) -> None:
    # The group and triangle spheres skip only what cannot be nearer: the answer is
    # every point's distance to its nearest triangle, for group counts with and
    # without a partial last group; near every corner and far away.
    g = np.random.default_rng(m)
    tri = np.cumsum(g.normal(size=(m, 3, 3)) * 0.2, axis=0)  # a strip: neighbours near
    pts = np.concatenate([g.normal(size=(500, 3)) * 2.0, tri.reshape(-1, 3)[: 3 * m : 5] + 1e-3])
    got = c_hull.nearest_distances(pts, tri)
    assert np.allclose(got, _brute_nearest(pts, tri), rtol=1e-9, atol=1e-12)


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
def test_palette_rows_match_numba_and_numpy_interp(seed: int) -> None:
    altitude, low, high, xs, ys, colors, weights, blend = _palette_case(seed)
    if seed % 3 == 0:
        assert np.any(np.diff(xs) == 0.0)  # the table with coinciding knots is exercised
    want = lookup((altitude - low) / (high - low), colors, weights, blend)
    for fn in (c_terrain.palette_rows, nb_terrain.palette_rows):
        out = np.empty((len(altitude), 3))
        fn(altitude, low, high, xs, ys, out)
        assert out.tobytes() == want.tobytes(), fn.__module__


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
def test_face_rows_match_numba_and_numpy(case: int) -> None:
    corners = _face_rows_cases()[case]
    c = corners.reshape(-1, 3, corners.shape[1])
    same = np.array_equal(c[:, 0], c[:, 1]) and np.array_equal(c[:, 0], c[:, 2])
    assert same == (case % 5 in (0, 4))  # the cases are what they say
    for k in (c_geometry, nb_geometry):
        out = np.empty((len(c), corners.shape[1]), np.float32)
        assert k.face_rows(corners, out) is same, k
        if same:
            assert out.tobytes() == np.ascontiguousarray(c[:, 0]).tobytes()


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_rank_rows_match_numba_and_numpy_unique(k: int) -> None:
    g = np.random.default_rng(k)
    for n in (1, 2, 5, 4096, 60_000):
        rows = g.normal(size=(40, k)).astype(np.float32)[g.integers(0, 40, n)]  # repeats
        rows[: n // 3] = g.normal(scale=1e3, size=(n // 3, k)).astype(np.float32)
        rows[rows == 0.0] = 1.0  # no -0.0 (unique_rows hands those to numpy)
        want_rows, want_rank = np.unique(rows, axis=0, return_inverse=True)
        for kern in (c_geometry, nb_geometry):
            rank, first = np.empty(n, np.int64), np.empty(n, np.int64)
            d = kern.rank_rows(rows.view(np.uint32), rank, first)
            assert d == len(want_rows), kern
            assert np.array_equal(rank, want_rank.reshape(-1)), kern
            assert rows[first[:d]].tobytes() == want_rows.tobytes(), kern


def test_rank_rows_refuses_rows_wider_than_four() -> None:
    with pytest.raises(ValueError, match="1 to 4 columns"):
        c_geometry.rank_rows(
            np.zeros((3, 5), np.uint32), np.empty(3, np.int64), np.empty(3, np.int64)
        )
