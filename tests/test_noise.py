"""Improved Perlin noise, the seeded permutation, the fractal sums and the terrain height."""

from __future__ import annotations

import hashlib
import math
import subprocess
import sys

import numpy as np
import pytest

from planetbake import rng
from planetbake.geometry.icosphere import icosphere_levels
from planetbake.noise import FRACTALS, perlin3
from planetbake.noise.fractal import FractalParams, fbm, fractal, hetero, ridged
from planetbake.noise.perlin import doubled
from planetbake.noise.terrace import terraced
from planetbake.preset.model import NoiseLayer, Preset, Terrain
from planetbake.terrain.height import heights

# Ken Perlin's own permutation from his Java reference (mrl.nyu.edu/~perlin/noise/).
PERLIN_P = [
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225,
    140, 36, 103, 30, 69, 142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148,
    247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219, 203, 117, 35, 11, 32,
    57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175,
    74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122,
    60, 211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54,
    65, 25, 63, 161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169,
    200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173, 186, 3, 64,
    52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212,
    207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213,
    119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43, 172, 9,
    129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104,
    218, 246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162, 241,
    81, 51, 145, 235, 249, 14, 239, 107, 49, 192, 214, 31, 181, 199, 106, 157,
    184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93,
    222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
]  # fmt: skip

# Golden values, computed once (numpy 2.4, x86-64) and pinned: they must not change
# across machines, Python or numpy versions (rng.py and perlin.py promise that).
GOLDEN_DERIVE_SEED = 6203650452494842096  # rng.derive_seed(1, "terrain", 0)
GOLDEN_PERM_SHA256 = "3da6cc100cb6564592b47d3c24fca122589e152021fd347bd0b157364821c39e"
GOLDEN_PERM_HEAD = [136, 162, 62, 52, 141, 188, 131, 82]
GOLDEN_GRID_SHA256 = "729eb501ea7b24ac1ce3043f2c81b9416401315f033d2ddd44fe9f2e133945de"

# Lipschitz constant of improved noise, for any permutation. The noise is
# sum_c W_c(p) g_c . (p - c) over the 8 cell corners c (W_c products of fades), so
# |d/de n| <= sum_c max_g [ (grad W_c . e)(g . (p - c)) + W_c (g . e) ], choosing the
# best of the 12 gradients independently per corner. A dense search over p and e puts
# the maximum of that bound at the cell centre along an axis: there W_c = 1/8,
# |dW_c/dz| = (1/4) fade'(1/2) = 15/32, and each corner contributes at most 15/32, so
# 8 * 15/32 = 3.75. Measured on 10^6 random points the largest slope is about 2.8.
# (K = 3 would pass here but is not a guarantee, so the test uses the bound.)
LIPSCHITZ = 3.75


# --- a scalar transcription of Perlin's 2002 Java reference ------------------------


def _ref_fade(t: float) -> float:
    return t * t * t * (t * (t * 6 - 15) + 10)


def _ref_lerp(t: float, a: float, b: float) -> float:
    return a + t * (b - a)


def _ref_grad(hash_: int, x: float, y: float, z: float) -> float:
    h = hash_ & 15
    u = x if h < 8 else y
    v = y if h < 4 else (x if h == 12 or h == 14 else z)
    return (u if (h & 1) == 0 else -u) + (v if (h & 2) == 0 else -v)


def ref_noise(x: float, y: float, z: float, perm: list[int]) -> float:
    p = list(perm) + list(perm)
    fx, fy, fz = math.floor(x), math.floor(y), math.floor(z)
    X, Y, Z = fx & 255, fy & 255, fz & 255  # Perlin's names
    x, y, z = x - fx, y - fy, z - fz
    u, v, w = _ref_fade(x), _ref_fade(y), _ref_fade(z)
    A = p[X] + Y
    AA, AB = p[A] + Z, p[A + 1] + Z
    B = p[X + 1] + Y
    BA, BB = p[B] + Z, p[B + 1] + Z
    g = _ref_grad
    return _ref_lerp(
        w,
        _ref_lerp(
            v,
            _ref_lerp(u, g(p[AA], x, y, z), g(p[BA], x - 1, y, z)),
            _ref_lerp(u, g(p[AB], x, y - 1, z), g(p[BB], x - 1, y - 1, z)),
        ),
        _ref_lerp(
            v,
            _ref_lerp(u, g(p[AA + 1], x, y, z - 1), g(p[BA + 1], x - 1, y, z - 1)),
            _ref_lerp(u, g(p[AB + 1], x, y - 1, z - 1), g(p[BB + 1], x - 1, y - 1, z - 1)),
        ),
    )


def _reference_points() -> np.ndarray:
    """~500 points: wide (negative, beyond the 256 period), small, on and near the lattice."""
    g = np.random.default_rng(20020101)
    wide = g.uniform(-700.0, 700.0, (250, 3))
    small = g.uniform(-2.0, 2.0, (100, 3))
    lattice = g.integers(-300, 300, (50, 3)).astype(np.float64)
    partly = g.uniform(-50.0, 50.0, (50, 3))
    partly[:25, 0] = np.round(partly[:25, 0])
    partly[25:, 1:] = np.round(partly[25:, 1:])
    near = lattice[:50] + g.choice([-1e-12, 1e-12, -1e-9, 0.5], size=(50, 3))
    return np.concatenate([wide, small, lattice, partly, near])


def _golden_grid() -> np.ndarray:
    """4096 points from integer arithmetic and correctly rounded IEEE ops only."""
    k = np.arange(4096)
    ijk = np.stack([k % 16 - 8, (k // 16) % 16 - 8, k // 256 - 8], axis=1)
    return ijk / 7.0 * np.array([1.0, 1.5, 2.5])


@pytest.fixture(scope="module")
def perm() -> np.ndarray:
    return rng.permutation(1, "terrain", 0)


@pytest.fixture(scope="module")
def sphere6() -> tuple[np.ndarray, np.ndarray]:
    """Level-6 icosphere vertices and its undirected edges (each once)."""
    s = icosphere_levels([6])[6]
    f = s.faces
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    return s.vertices, np.unique(np.sort(e, axis=1), axis=0)


# --- Perlin noise ------------------------------------------------------------------


def test_reference_transcription_matches_perlins_published_value():
    # Perlin's Java reference prints noise(3.14, 42, 7) = 0.13691995878400012.
    assert sorted(PERLIN_P) == list(range(256))
    assert ref_noise(3.14, 42.0, 7.0, PERLIN_P) == 0.13691995878400012
    assert perlin3(np.array([[3.14, 42.0, 7.0]]), np.array(PERLIN_P))[0] == 0.13691995878400012


@pytest.mark.parametrize("which", ["perlin", "seeded"])
def test_matches_scalar_reference_exactly(perm, which):
    table = PERLIN_P if which == "perlin" else perm.tolist()
    pts = _reference_points()
    expected = np.array([ref_noise(x, y, z, table) for x, y, z in pts.tolist()])
    got = perlin3(pts, np.asarray(table))
    # Only +, -, *, floor on both sides, in the same order: bit-identical, not just close.
    # (-0.0 vs 0.0 can differ; it compares equal, which is all that matters.)
    assert np.array_equal(got, expected), np.abs(got - expected).max()


def test_zero_on_integer_lattice(perm):
    g = np.random.default_rng(5)
    pts = g.integers(-1000, 1000, (2000, 3)).astype(np.float64)
    pts[:6] = [[0, 0, 0], [1, 1, 1], [-1, -1, -1], [255, 256, 257], [-256, 0, 512], [7, -3, 2]]
    assert np.all(perlin3(pts, perm) == 0.0)


def test_period_256(perm):
    # Dyadic points so that adding 256 is exact and the fractional parts are unchanged.
    k = np.arange(3000)
    pts = np.stack([k % 17, (k * 7) % 23, (k * 13) % 29], axis=1) / 8.0 - 1.5
    base = perlin3(pts, perm)
    for shift in ([256.0, 0, 0], [0, -256.0, 0], [512.0, 256.0, -768.0]):
        assert np.array_equal(perlin3(pts + np.array(shift), perm), base)


def test_golden_permutation_and_seed():
    assert rng.derive_seed(1, "terrain", 0) == GOLDEN_DERIVE_SEED
    p = rng.permutation(1, "terrain", 0)
    assert p.dtype == np.int32 and p.shape == (256,)
    assert sorted(p.tolist()) == list(range(256))
    assert p[:8].tolist() == GOLDEN_PERM_HEAD
    assert hashlib.sha256(p.astype("<i4").tobytes()).hexdigest() == GOLDEN_PERM_SHA256


def test_golden_noise_grid(perm):
    n = perlin3(_golden_grid(), perm)
    assert hashlib.sha256(n.astype("<f8").tobytes()).hexdigest() == GOLDEN_GRID_SHA256


def test_deterministic_and_perm_dtype_independent(perm):
    pts = np.random.default_rng(9).uniform(-20, 20, (5000, 3))
    a = perlin3(pts, rng.permutation(1, "terrain", 0))
    b = perlin3(pts, rng.permutation(1, "terrain", 0))
    assert a.tobytes() == b.tobytes()
    assert perlin3(pts, perm.astype(np.int64)).tobytes() == a.tobytes()
    assert perlin3(pts, perm.tolist()).tobytes() == a.tobytes()


@pytest.mark.parametrize(
    "other", [(2, "terrain", 0), (1, "terrain", 1), (1, "ocean", 0), (1_000_003, "terrain", 0)]
)
def test_different_streams_differ(perm, other):
    q = rng.permutation(*other)
    assert not np.array_equal(q, perm)
    pts = np.random.default_rng(11).uniform(-10, 10, (5000, 3))
    a, b = perlin3(pts, perm), perlin3(pts, q)
    assert np.mean(a != b) > 0.95
    assert np.corrcoef(a, b)[0, 1] < 0.3


@pytest.mark.parametrize("bad", [np.arange(255), np.arange(257), np.r_[0, np.arange(255)]])
def test_rejects_non_permutation(bad):
    with pytest.raises(ValueError):
        doubled(bad)
    with pytest.raises(ValueError):
        perlin3(np.zeros((1, 3)), bad)


def test_range(perm):
    pts = np.random.default_rng(13).uniform(-1000, 1000, (1_000_000, 3))
    n = perlin3(pts, perm)
    assert np.all(np.abs(n) <= 1.0)
    # Not accidentally scaled down either: random points reach close to the bound.
    assert np.abs(n).max() > 0.9
    assert abs(n.mean()) < 0.01
    # Random sampling misses the extreme corners: the true supremum of improved noise
    # is about 1.0363 (all 8 corner gradients aimed at a point near the cell centre).
    # With this permutation it exceeds 1 here, which is why every fractal clips.
    worst = perlin3(np.array([[124.48, 215.355, 73.5]]), perm)[0]
    assert 1.0 < worst <= 1.0364


def test_lipschitz_continuity(perm):
    g = np.random.default_rng(17)
    pts = g.uniform(-100, 100, (200_000, 3))
    base = perlin3(pts, perm)
    for h in (1e-2, 1e-4, 1e-6):
        d = g.normal(size=pts.shape)
        d *= h / np.linalg.norm(d, axis=1, keepdims=True)
        q = pts + d
        dist = np.linalg.norm(q - pts, axis=1)
        diff = np.abs(perlin3(q, perm) - base)
        assert np.all(diff <= LIPSCHITZ * dist + 1e-13)


def test_independent_of_chunking(perm):
    pts = np.random.default_rng(19).uniform(-300, 300, (200_000, 3))
    whole = perlin3(pts, perm)
    for cut in (100_000, 65_537, 1):
        parts = np.concatenate([perlin3(pts[:cut], perm), perlin3(pts[cut:], perm)])
        assert parts.tobytes() == whole.tobytes()
    # Each point on its own gives the same bits too (checked on a sample).
    for i in range(0, 200_000, 20_011):
        assert perlin3(pts[i : i + 1], perm)[0] == whole[i]


# --- fractal sums ------------------------------------------------------------------

FLAT = {"terraced"}  # kinds whose values are piecewise constant by design

PARAM_SETS = [
    FractalParams(),
    FractalParams(octaves=1),
    FractalParams(octaves=8, lacunarity=1.0, persistence=1.0),
    FractalParams(octaves=6, offset=0.0, gain=8.0),
    FractalParams(octaves=6, offset=2.0, gain=0.0, lacunarity=4.0),
    FractalParams(octaves=10, frequency=3.0, persistence=0.9, offset=0.5),
]


def test_registry_matches_preset_kinds():
    kinds = NoiseLayer.model_json_schema()["properties"]["kind"]["enum"]
    assert kinds == [*FRACTALS, "map"]  # the fractals, and the height-map layer
    for kind in FRACTALS:
        assert NoiseLayer(kind=kind).kind == kind
    assert NoiseLayer(kind="map", path="h.png").kind == "map"
    with pytest.raises(
        ValueError, match="Input should be 'fbm', 'hetero', 'ridged', 'terraced' or 'map'"
    ):
        NoiseLayer(kind="worley")
    assert FRACTALS["fbm"] is fbm and FRACTALS["hetero"] is hetero
    assert FRACTALS["ridged"] is ridged and FRACTALS["terraced"] is terraced


@pytest.mark.parametrize("kind", sorted(FRACTALS))
@pytest.mark.parametrize("params", PARAM_SETS, ids=range(len(PARAM_SETS)))
def test_fractal_range_and_determinism(perm, kind, params):
    pts = np.random.default_rng(23).uniform(-4, 4, (20_000, 3))
    out = fractal(kind, pts, perm, params)
    assert out.shape == (20_000,) and out.dtype == np.float64
    assert np.all(np.isfinite(out))
    assert np.all((out >= -1.0) & (out <= 1.0))
    # The normalisation is a true bound, so the clip is a safety net, not the rule
    # (terraced noise is flat on purpose: its lowest and highest treads are -1 and 1).
    assert kind in FLAT or np.mean(np.abs(out) == 1.0) < 0.01
    assert out.std() > 0.02
    again = FRACTALS[kind](pts.copy(), rng.permutation(1, "terrain", 0), params)
    assert again.tobytes() == out.tobytes()
    # fractal() accepts any array-like.
    assert fractal(kind, pts.tolist(), perm, params).tobytes() == out.tobytes()


@pytest.mark.parametrize("kind", sorted(FRACTALS))
def test_fractal_seed_changes_output(perm, kind):
    pts = np.random.default_rng(29).uniform(-4, 4, (5000, 3))
    a = fractal(kind, pts, perm, FractalParams())
    b = fractal(kind, pts, rng.permutation(2, "terrain", 0), FractalParams())
    # Two terraced fields share their tread levels: a point may lie on the same one in both.
    assert np.mean(a != b) > (0.6 if kind in FLAT else 0.95)


@pytest.mark.parametrize("frequency", [1.0, 1.7, 4.0])
def test_fbm_one_octave_is_plain_noise(perm, frequency):
    pts = np.random.default_rng(31).uniform(-5, 5, (10_000, 3))
    params = FractalParams(octaves=1, frequency=frequency)
    assert np.array_equal(fbm(pts, perm, params), perlin3(pts * frequency, perm))
    assert np.array_equal(hetero(pts, perm, params), perlin3(pts * frequency, perm))


def test_fbm_is_normalised_weighted_sum(perm):
    pts = np.random.default_rng(37).uniform(-5, 5, (10_000, 3))
    params = FractalParams(octaves=3, frequency=1.3, lacunarity=2.5, persistence=0.4)
    want = (
        perlin3(pts * 1.3, perm)
        + 0.4 * perlin3(pts * (1.3 * 2.5), perm)
        + 0.16 * perlin3(pts * (1.3 * 2.5 * 2.5), perm)
    ) / 1.56
    np.testing.assert_allclose(fbm(pts, perm, params), want, rtol=0, atol=1e-14)


def _ref_octaves(params: FractalParams) -> list[tuple[float, float]]:
    return [
        (params.frequency * params.lacunarity**i, params.persistence**i)
        for i in range(params.octaves)
    ]


def _ref_hetero(pts: np.ndarray, p: np.ndarray, params: FractalParams) -> np.ndarray:
    """The docstring's recurrence: h_i = h_{i-1} + a_i clamp(h_{i-1} + offset - 1, 0, 1) n_i."""
    octs = _ref_octaves(params)
    h = perlin3(pts * octs[0][0], p)
    for f, a in octs[1:]:
        h = h + a * np.clip(h + params.offset - 1.0, 0.0, 1.0) * perlin3(pts * f, p)
    return np.clip(h / sum(a for _, a in octs), -1.0, 1.0)


def _ref_ridged(pts: np.ndarray, p: np.ndarray, params: FractalParams) -> np.ndarray:
    """Musgrave's ridged multifractal as the docstring states it, mapped to [-1, 1]."""
    octs = _ref_octaves(params)
    total, prev = np.zeros(pts.shape[0]), None
    for f, a in octs:
        s = (params.offset - np.abs(perlin3(pts * f, p))) ** 2
        if prev is not None:
            s = s * np.clip(params.gain * prev, 0.0, 1.0)
        total += a * s
        prev = s
    bound = max(params.offset, abs(params.offset - 1.0)) ** 2
    return np.clip(2.0 * total / (bound * sum(a for _, a in octs)) - 1.0, -1.0, 1.0)


@pytest.mark.parametrize("params", PARAM_SETS, ids=range(len(PARAM_SETS)))
def test_multifractals_match_their_formulas(perm, params):
    pts = np.random.default_rng(53).uniform(-3, 3, (5000, 3))
    # pow vs repeated multiplication of the scale factors: equal to rounding only.
    np.testing.assert_allclose(hetero(pts, perm, params), _ref_hetero(pts, perm, params), atol=1e-9)
    np.testing.assert_allclose(ridged(pts, perm, params), _ref_ridged(pts, perm, params), atol=1e-9)


def _umbrella_roughness(h: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """|h_v - mean of its neighbours| per vertex: a discrete Laplacian, blind to slope."""
    s = np.zeros_like(h)
    c = np.zeros_like(h)
    np.add.at(s, edges[:, 0], h[edges[:, 1]])
    np.add.at(s, edges[:, 1], h[edges[:, 0]])
    np.add.at(c, edges[:, 0], 1.0)
    np.add.at(c, edges[:, 1], 1.0)
    return np.abs(h - s / c)


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("frequency", [1.0, 2.0])
def test_hetero_lowlands_smoother_than_highlands(sphere6, seed, frequency):
    v, edges = sphere6
    p = rng.permutation(seed, "terrain", 0)
    params = FractalParams(frequency=frequency)

    def low_high_ratios(h):
        a, b = h[edges[:, 0]], h[edges[:, 1]]
        step = np.abs(a - b)
        low, high = (a < -0.1) & (b < -0.1), (a > 0.1) & (b > 0.1)
        assert low.sum() > 1000 and high.sum() > 1000
        rough = _umbrella_roughness(h, edges)
        return step[high].mean() / step[low].mean(), rough[h > 0.1].mean() / rough[h < -0.1].mean()

    step_ratio, rough_ratio = low_high_ratios(hetero(v, p, params))
    # Per-edge height steps mix in the large-scale slope, so the contrast is modest...
    assert step_ratio > 1.05
    # ... the Laplacian isolates the small-scale detail: measured 3.5 to 6.5.
    assert rough_ratio > 2.0
    # Control: plain fBm has no such asymmetry (measured 0.97 to 1.03), so the
    # contrast comes from the multifractal, not from the measure.
    _, fbm_ratio = low_high_ratios(fbm(v, p, params))
    assert 0.8 < fbm_ratio < 1.25


def test_hetero_adds_no_detail_below_sea_level(perm):
    """With offset 1 an octave's weight is clamp(h, 0, 1): where the first octave is
    negative nothing is ever added, so the lowlands are the bare first octave."""
    pts = np.random.default_rng(41).uniform(-3, 3, (20_000, 3))
    params = FractalParams(frequency=1.5)
    n0 = perlin3(pts * 1.5, perm)
    h = hetero(pts, perm, params)
    norm = sum(0.5**i for i in range(params.octaves))
    low = n0 < 0
    assert low.mean() > 0.3
    np.testing.assert_allclose(h[low], n0[low] / norm, rtol=0, atol=1e-15)
    assert np.mean(np.abs(h[~low] - n0[~low] / norm) > 1e-6) > 0.9


def test_ridged_single_octave_closed_form(perm):
    pts = np.random.default_rng(43).uniform(-3, 3, (20_000, 3))
    n = perlin3(pts, perm)
    out = ridged(pts, perm, FractalParams(octaves=1))
    np.testing.assert_allclose(out, 2.0 * (1.0 - np.abs(n)) ** 2 - 1.0, rtol=0, atol=1e-15)
    # Ridge crests are where the noise crosses zero: the maximum 1 on the lattice.
    lattice = np.random.default_rng(44).integers(-50, 50, (100, 3)).astype(np.float64)
    assert np.all(ridged(lattice, perm, FractalParams(octaves=1)) == 1.0)


@pytest.mark.parametrize("frequency", [1.0, 2.0])
def test_ridged_high_values_follow_zero_crossings(perm, frequency):
    pts = np.random.default_rng(47).uniform(-4, 4, (100_000, 3))
    n0 = np.abs(perlin3(pts * frequency, perm))
    r = ridged(pts, perm, FractalParams(frequency=frequency))
    top = r >= np.quantile(r, 0.95)
    bottom = r <= np.quantile(r, 0.05)
    # Measured: mean |n0| about 0.03 on the top 5 %, 0.22 overall.
    assert n0[top].mean() < 0.25 * n0.mean()
    assert n0[bottom].mean() > n0.mean()
    assert np.corrcoef(r, -n0)[0, 1] > 0.7


# --- terrain height ------------------------------------------------------------------


def test_heights_default_terrain():
    lv = icosphere_levels([4, 5])
    terrain = Preset().terrain.params()
    h5 = heights(lv[5].vertices, terrain, 1)
    assert h5.shape == (lv[5].vertices.shape[0],)
    assert np.all((h5 >= -1.0) & (h5 <= 1.0))
    assert h5.std() > 0.1
    assert np.mean(np.abs(h5) == 1.0) < 0.05
    # Deterministic, and shared LOD vertices get bit-identical heights.
    assert heights(lv[5].vertices, terrain, 1).tobytes() == h5.tobytes()
    h4 = heights(lv[4].vertices, terrain, 1)
    assert h4.tobytes() == h5[: h4.shape[0]].tobytes()
    # The seed changes the terrain.
    for seed in (2, 12345):
        other = heights(lv[5].vertices, terrain, seed)
        assert np.all((other >= -1.0) & (other <= 1.0))
        assert np.mean(other != h5) > 0.95


def test_each_terrain_layer_draws_its_own_permutation():
    # Two identical layers sum to one layer's heights if they share a permutation.
    dirs = icosphere_levels([4])[4].vertices
    layer = NoiseLayer(kind="fbm", weight=1.0, octaves=3)
    one = Terrain(layers=(layer,), scale=1.0, offset=0.0)
    two = Terrain(layers=(layer, layer), scale=1.0, offset=0.0)
    h1, h2 = heights(dirs, one.params(), 5), heights(dirs, two.params(), 5)
    assert np.mean(np.abs(h2 - h1) > 1e-6) > 0.9
    # Layer i is noise of the stream (seed, "terrain", i), whatever the other layers are.
    params = FractalParams(octaves=3, frequency=layer.frequency)
    parts = [fractal("fbm", dirs, rng.permutation(5, "terrain", i), params) for i in (0, 1)]
    np.testing.assert_allclose(h2, np.clip((parts[0] + parts[1]) / 2.0, -1, 1), atol=1e-12)


# --- the compiled kernels against the numpy formulation they replaced ------------------
#
# perlin.py and fractal.py were numpy until the compiled kernels (planetbake 0.1.0); that
# code is kept here as the reference, verbatim but for names and the 65,536-point
# chunks (which never changed a bit): the kernels must give its bytes, signed zeros
# included, for any input (array_equal alone would let -0.0 pass for 0.0).

_NP_GX = np.array([1, -1, 1, -1, 1, -1, 1, -1, 0, 0, 0, 0, 1, 0, -1, 0], dtype=np.float64)
_NP_GY = np.array([1, 1, -1, -1, 0, 0, 0, 0, 1, -1, 1, -1, 1, -1, 1, -1], dtype=np.float64)
_NP_GZ = np.array([0, 0, 0, 0, 1, 1, -1, -1, 1, 1, -1, -1, 0, 1, 0, -1], dtype=np.float64)


def _np_fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def _np_grad(h, x, y, z):
    h = h & 15
    return _NP_GX[h] * x + _NP_GY[h] * y + _NP_GZ[h] * z


def _np_lerp(t, a, b):
    return a + t * (b - a)


def np_perlin3(points: np.ndarray, perm: np.ndarray) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    p = np.concatenate([np.asarray(perm, np.int64)] * 2)
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    fx, fy, fz = np.floor(x), np.floor(y), np.floor(z)
    xi = fx.astype(np.int64) & 255
    yi = fy.astype(np.int64) & 255
    zi = fz.astype(np.int64) & 255
    x, y, z = x - fx, y - fy, z - fz
    u, v, w = _np_fade(x), _np_fade(y), _np_fade(z)
    a = p[xi] + yi
    aa, ab = p[a] + zi, p[a + 1] + zi
    b = p[xi + 1] + yi
    ba, bb = p[b] + zi, p[b + 1] + zi
    x1, y1, z1 = x - 1.0, y - 1.0, z - 1.0
    g, lerp = _np_grad, _np_lerp
    return lerp(
        w,
        lerp(
            v,
            lerp(u, g(p[aa], x, y, z), g(p[ba], x1, y, z)),
            lerp(u, g(p[ab], x, y1, z), g(p[bb], x1, y1, z)),
        ),
        lerp(
            v,
            lerp(u, g(p[aa + 1], x, y, z1), g(p[ba + 1], x1, y, z1)),
            lerp(u, g(p[ab + 1], x, y1, z1), g(p[bb + 1], x1, y1, z1)),
        ),
    )


def _np_octaves(params: FractalParams) -> list[tuple[float, float]]:
    out, f, a = [], params.frequency, 1.0
    for _ in range(params.octaves):
        out.append((f, a))
        f *= params.lacunarity
        a *= params.persistence
    return out


def np_fbm(points, perm, params):
    total = np.zeros(points.shape[0])
    norm = 0.0
    for f, a in _np_octaves(params):
        total += a * np_perlin3(points * f, perm)
        norm += a
    return np.clip(total / norm, -1.0, 1.0)


def np_hetero(points, perm, params):
    octs = _np_octaves(params)
    h = np_perlin3(points * octs[0][0], perm)
    norm = 1.0
    shift = params.offset - 1.0
    for f, a in octs[1:]:
        w = np.clip(h + shift, 0.0, 1.0)
        h = h + a * w * np_perlin3(points * f, perm)
        norm += a
    return np.clip(h / norm, -1.0, 1.0)


def np_ridged(points, perm, params):
    octs = _np_octaves(params)
    bound = max(params.offset, abs(params.offset - 1.0)) ** 2
    result = np.zeros(points.shape[0])
    weight = np.ones(points.shape[0])
    norm = 0.0
    for i, (f, a) in enumerate(octs):
        signal = params.offset - np.abs(np_perlin3(points * f, perm))
        signal *= signal
        if i:
            signal *= weight
        weight = np.clip(signal * params.gain, 0.0, 1.0)
        result += a * signal
        norm += a
    return np.clip(2.0 * result / (bound * norm) - 1.0, -1.0, 1.0)


def np_terraced(pts, perm, params):
    """noise.terrace.terraced's formula over numpy's fBm, in its order."""
    steps = float(params.steps)
    t = (np.clip(2.0 * np_fbm(pts, perm, params), -1.0, 1.0) + 1.0) * 0.5 * steps
    k = np.minimum(np.floor(t), steps - 1.0)
    f = np.clip((t - k - (1.0 - 0.3)) / 0.3, 0.0, 1.0)
    return 2.0 * (k + f * f * (3.0 - 2.0 * f)) / steps - 1.0


NP_FRACTALS = {"fbm": np_fbm, "hetero": np_hetero, "ridged": np_ridged, "terraced": np_terraced}


@pytest.mark.parametrize("steps", [1, 3, 6])
def test_terraced_noise_is_flat_treads_and_steep_risers(sphere6, steps):
    """Most of the surface lies exactly on one of ``steps`` + 1 tread levels (mesa tops
    and the floors between), the rest on the risers between them."""
    params = FractalParams(octaves=4, frequency=1.6, steps=steps)
    h = FRACTALS["terraced"](sphere6[0], rng.permutation(2, "terrain", 0), params)
    assert h.min() >= -1.0 and h.max() <= 1.0
    levels = 2.0 * np.arange(steps + 1) / steps - 1.0
    on_tread = np.isclose(h[:, None], levels[None], atol=1e-12).any(axis=1)
    assert on_tread.mean() > 0.6
    used = np.unique(np.round(h[on_tread], 9))
    assert len(used) >= min(steps, 3)


def _kernel_points() -> np.ndarray:
    """Random points of several scales, lattice points, near-lattice points and signed zeros."""
    g = np.random.default_rng(2026)
    lattice = g.integers(-600, 600, (3000, 3)).astype(np.float64)
    near = lattice + g.choice([-1e-13, 1e-13, -0.5, 0.5, -0.0, 0.0], size=lattice.shape)
    zeros = g.choice([-0.0, 0.0, 1.0, -1.0], size=(500, 3))
    return np.concatenate(
        [
            _reference_points(),
            g.uniform(-1000.0, 1000.0, (20_000, 3)),
            g.uniform(-1.0, 1.0, (5_000, 3)),
            g.normal(size=(5_000, 3)),  # the unit-sphere scale the terrain samples
            lattice,
            near,
            zeros,
        ]
    )


@pytest.mark.parametrize("which", ["perlin", "seeded"])
def test_kernel_bytes_match_numpy_formulation(perm, which):
    table = np.asarray(PERLIN_P) if which == "perlin" else perm
    pts = _kernel_points()
    assert perlin3(pts, table).tobytes() == np_perlin3(pts, table).tobytes()


@pytest.mark.parametrize("kind", sorted(FRACTALS))
@pytest.mark.parametrize("params", PARAM_SETS, ids=range(len(PARAM_SETS)))
def test_fractal_kernels_bytes_match_numpy_formulation(perm, kind, params):
    pts = _kernel_points()[::3] * 0.1  # fractals multiply up the frequency
    got = FRACTALS[kind](pts, perm, params)
    assert got.tobytes() == NP_FRACTALS[kind](pts, perm, params).tobytes()


@pytest.mark.parametrize("n", [0, 1, 255, 256, 257, 511, 513, 3000])
def test_block_edges(perm, n):
    # The kernels work in blocks of 256 points: every size gives each point its own value.
    pts = np.random.default_rng(59).uniform(-30, 30, (3000, 3))[:n]
    assert perlin3(pts, perm).tobytes() == np_perlin3(pts, perm).tobytes()
    params = FractalParams(octaves=3)
    for kind, fn in FRACTALS.items():
        assert fn(pts, perm, params).tobytes() == NP_FRACTALS[kind](pts, perm, params).tobytes()


def test_independent_of_thread_count(perm):
    from planetbake import _native

    pts = np.random.default_rng(61).uniform(-100, 100, (300_001, 3))
    params = FractalParams(octaves=4)
    try:
        runs = []
        for threads in (1, 2, 3, 7):
            _native.set_num_threads(threads)
            runs.append(
                [perlin3(pts, perm).tobytes()]
                + [fn(pts, perm, params).tobytes() for fn in FRACTALS.values()]
            )
    finally:
        _native.set_num_threads(0)
    assert all(r == runs[0] for r in runs[1:])


def test_strided_and_read_only_points(perm):
    base = np.random.default_rng(67).uniform(-10, 10, (4000, 6))
    view = base[:, ::2]  # not contiguous
    want = np_perlin3(view, perm).tobytes()
    assert perlin3(view, perm).tobytes() == want
    frozen = np.ascontiguousarray(view)
    frozen.setflags(write=False)
    assert perlin3(frozen, perm).tobytes() == want
    assert (
        perlin3(view.astype(np.float32), perm).tobytes()
        == np_perlin3(view.astype(np.float32), perm).tobytes()
    )


def test_non_finite_and_huge_points(perm):
    pts = np.array(
        [
            [np.inf, 0.5, 0.5],
            [0.5, -np.inf, 0.5],
            [0.5, 0.5, np.nan],
            [2.0**70, 2.0**80, -(2.0**90)],  # integers: a lattice point
            [1e300, -1e300, 0.0],
            [2.0**63, -(2.0**63), 2.0**62],
        ]
    )
    n = perlin3(pts, perm)
    assert np.all(np.isnan(n[:3]))
    assert np.all(n[3:] == 0.0)
    for fn in FRACTALS.values():
        out = fn(pts, perm, FractalParams(octaves=3))
        assert np.all(np.isnan(out[:3])) and np.all(np.isfinite(out[3:]))


@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((4, 2)), np.zeros((2, 3, 3))])
def test_rejects_points_of_wrong_shape(perm, bad):
    with pytest.raises(ValueError):
        perlin3(bad, perm)
    for fn in FRACTALS.values():
        with pytest.raises(ValueError):
            fn(bad, perm, FractalParams())


def test_rejects_zero_octaves(perm):
    for fn in FRACTALS.values():
        with pytest.raises(ValueError):
            fn(np.zeros((4, 3)), perm, FractalParams(octaves=0))


# --- loading: lazy ------------------------------------------------------------------


def test_importing_the_cli_and_the_core_does_not_load_the_kernels():
    code = (
        "import sys\n"
        "import planetbake.cli, planetbake.noise, planetbake.noise.fractal\n"
        "import planetbake.geometry.icosphere, planetbake.geometry.mesh\n"
        "assert 'planetbake._native' not in sys.modules, 'the library loaded at import time'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_perlin3_into_a_given_array_is_the_same_noise() -> None:
    pts = np.random.default_rng(4).uniform(-20, 20, size=(5000, 3))
    perm = rng.permutation(9, "out")
    buf = np.full(5000, np.nan)
    assert perlin3(pts, perm, buf) is buf
    assert buf.tobytes() == perlin3(pts, perm).tobytes()
    for bad in (np.empty(4999), np.empty(5000, np.float32), np.empty(10000)[::2]):
        with pytest.raises(ValueError, match="out must be"):
            perlin3(pts, perm, bad)
