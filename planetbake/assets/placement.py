"""Scattering assets over a planet: blue-noise sites, surface hits, rules, transforms.

The pieces take plain arrays so the caller can evaluate them on exactly what
is exported (the terrain's own height function and the most detailed LOD):

1. ``poisson_sphere(r, rng)``: blue-noise unit directions, no two closer than
   r (straight-line distance), by Bridson's dart throwing on a 3D grid of
   r / sqrt(3) cells, every active point of a batch at once.
2. ``surface_point(triangles, dirs)``: where rays from the planet's centre
   along ``dirs`` meet a triangle mesh, exactly (Moller-Trumbore in float64).
3. ``select(...)``: which candidates pass a ground layer's rules: above
   sea level, in an altitude band, under a slope limit, in a latitude band,
   in a moisture band, thinned by a density or cut to a count.
4. ``instance_transforms(...)``: upright on the radial direction or aligned
   to the surface normal, random yaw, scale jitter, bases sunk a little.

``scatter`` chains them; ``place_clouds`` fills a shell above the terrain.
Units: the planet's (its centre at the origin); directions are unit vectors.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .. import fmath
from ..geometry.icosphere import locate
from ..geometry.mesh import normalize
from ..geometry.sphere_grid import (  # noqa: F401  (MIN_SPACING re-exported)
    MAX_GRID_CELLS,
    MIN_SPACING,
    grid_dim,
)
from ..geometry.vectors import dot, norm
from ..noise.fractal import FractalParams, fbm
from ..rng import generator, normal, permutation
from ._common import RngLike, as_rng, check_range
from .transforms import Instances, make_instances, orient, pick_prototypes

# Neighbour cells of a grid of r / sqrt(3) cells that can hold a point closer
# than r: offsets in -2..2 on each axis, minus the 8 corners (a corner cell's
# nearest point is exactly r away). Nearest first (the dart's own cell, then
# its faces, edges, corners...): a dart's test stops at the first point within
# r, which the nearer cells hold more often; the answer is the same in any order.
_OFFSETS = np.array(
    [
        (i, j, k)
        for i in range(-2, 3)
        for j in range(-2, 3)
        for k in range(-2, 3)
        if not (abs(i) == 2 and abs(j) == 2 and abs(k) == 2)
    ]
)
_OFFSETS = _OFFSETS[np.argsort((_OFFSETS**2).sum(axis=1), kind="stable")]

# The clouds' coverage noise (frequency in cells per planet radius).
CLOUD_NOISE = FractalParams(octaves=3, frequency=1.6)


def spacing_for_count(n: int) -> float:
    """Poisson spacing r (chord) that yields about ``n`` points on the unit sphere.

    The sets ``poisson_sphere`` makes hold about 0.545 of the hexagonal
    packing density: n ~ 0.545 * 8 pi / (sqrt(3) r^2) (measured within a few
    per cent for n from 1,000 to 50,000).
    """
    if n < 1:
        raise ValueError("n must be positive")
    return math.sqrt(0.545 * 8.0 * math.pi / (math.sqrt(3.0) * n))


def poisson_sphere(
    min_distance: float, rng: RngLike, *, candidates: int = 30, batch: int = 1024
) -> np.ndarray:
    """Blue-noise unit directions (n, 3) float64, pairwise distance >= ``min_distance``.

    Bridson's algorithm on the sphere: every active point throws up to
    ``candidates`` darts at chord distance r..2r around itself; a dart is
    kept if no point lies within r (checked through a grid of r / sqrt(3)
    cells, at most one point per cell); a point whose darts all fail
    retires. A batch of active points throws at once; darts of one batch
    that conflict with each other keep only the lowest-numbered one. The
    set is maximal when the active list is empty: n ~ spacing_for_count's
    estimate. An int ``rng`` is a seed (stream ``"poisson"``).
    """
    r = float(min_distance)
    if not 0.0 < r < 2.0:
        raise ValueError(f"min_distance must lie in (0, 2), got {min_distance}")
    g = as_rng(rng, "poisson")
    cell = r / math.sqrt(3.0)
    pad = 2
    dim = grid_dim(r)
    if dim**3 > MAX_GRID_CELLS:
        raise ValueError(f"min_distance {r} is too small for the grid ({dim}^3 cells)")
    grid = np.full(dim**3, -1, dtype=np.int32)
    offsets = np.ascontiguousarray(
        (_OFFSETS[:, 0] * dim + _OFFSETS[:, 1]) * dim + _OFFSETS[:, 2], dtype=np.int64
    )
    r2 = r * r
    pts = np.empty((int(20.0 / r2) + 64, 3))
    count = 0

    from .._native import assets as kernels

    def admit(q: np.ndarray) -> np.ndarray:
        """Add darts q (m, 3) (already free of old points); returns the new indices.

        Darts of one batch that conflict keep the lowest-numbered one: each
        dart is entered in the grid as the code -2 - i, a dart sharing a cell
        with an earlier one or finding an earlier one within r is dropped.
        """
        nonlocal pts, count
        q = np.ascontiguousarray(q, dtype=np.float64)
        if count + q.shape[0] > pts.shape[0]:
            pts = np.concatenate([pts, np.empty((max(pts.shape[0], q.shape[0]), 3))])
        scratch = np.empty(q.shape[0], np.int64), np.empty(q.shape[0], bool)
        added = kernels.admit_darts(q, grid, offsets, pts, count, r2, cell, pad, dim, *scratch)
        count += added
        return np.arange(count - added, count)

    # Seeds: a few darts anywhere, so fronts start all over the sphere.
    seeds = normalize(normal(g, (min(64, max(1, int(1.0 / r2))), 3)))
    active = admit(seeds)
    rounds = (min(4, candidates), candidates - min(4, candidates))
    while active.size:
        act, rest = active[:batch], active[batch:]
        p = pts[act]
        alive = np.zeros(act.size, bool)
        picks = np.zeros((act.size, 3))
        todo = np.arange(act.size)
        for k in rounds:
            if k == 0 or todo.size == 0:
                continue
            psi = g.uniform(0.0, 2.0 * math.pi, size=(todo.size, k))
            # theta = 2 arcsin(min(u / 2, 1)): the chord u's angle.
            theta = 2.0 * fmath.arcsin(
                np.minimum(g.uniform(r, 2.0 * r, size=(todo.size, k)) / 2, 1)
            )
            # The kernel builds each point's darts in order, as the array
            # arithmetic would (e1 = perpendicular(p), e2 = p x e1; cos and sin
            # planetbake's, fmath), and stops at the first free one.
            chosen = np.empty(todo.size, np.int64)
            got = np.empty((todo.size, 3))
            kernels.throw_darts(
                np.ascontiguousarray(p[todo]),
                psi,
                theta,
                grid,
                offsets,
                pts,
                r2,
                cell,
                pad,
                dim,
                chosen,
                got,
            )
            has = chosen >= 0
            alive[todo[has]] = True
            picks[todo[has]] = got[has]
            todo = todo[~has]
        new = admit(picks[alive]) if alive.any() else np.zeros(0, np.int64)
        active = np.concatenate([rest, act[alive], new])
    return pts[:count].copy()


def _ray_hits(dr: np.ndarray, t3: np.ndarray, eps: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Moller-Trumbore for rays from the origin: (hit (m,) bool, distance (m,)).

    dr: (m, 3) unit directions; t3: (m, 3, 3) float64 triangles, pairwise.
    Edges count as inside (barycentric tolerance ``eps``), so no ray slips
    between two faces.
    """
    a = t3[:, 0]
    e1 = t3[:, 1] - a
    e2 = t3[:, 2] - a
    pv = np.cross(dr, e2)
    det = dot(e1, pv)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        tv = -a
        u = dot(tv, pv) * inv
        qv = np.cross(tv, e1)
        v = dot(dr, qv) * inv
        dist = dot(e2, qv) * inv
        hit = (det != 0) & (u >= -eps) & (v >= -eps) & (u + v <= 1.0 + eps) & (dist > 0)
    return hit, dist


def surface_point(
    triangles: np.ndarray,
    dirs: np.ndarray,
    chunk: int = 1 << 18,
    *,
    level: int | None = None,
    budget: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where rays from the origin along ``dirs`` meet a triangle mesh.

    triangles: (F, 3, 3) float32 or float64 corners (e.g. ``TriMesh.triangles()``
    of the exported planet LOD). dirs: (n, 3) directions (normalised here).
    Returns (points (n, 3) float64 on the hit face, face_index (n,) int64,
    normals (n, 3) float64 unit face normals, as wound). A ray that meets no
    face gets NaN point and normal and face -1; where several faces are hit
    (overhangs) the farthest wins, ties to the lower index.

    Cost: the faces are binned once by the direction of their centroid in a
    3D grid whose cells are at least as large as any face's angular reach,
    so a ray only meets faces of the 27 cells around its own: the faces
    sorted by cell once (F = 1.3 M at LOD 8 takes a fraction of a second),
    then a binary search of each ray's cells and about a few dozen exact
    ray-triangle tests per ray.

    level: when the triangles are the faces of an icosphere of this level, in
    its order, with every vertex moved along its own radius (a planet LOD),
    each ray's face is found by descending the subdivision instead
    (``geometry.icosphere.locate``): O(n * level), no binning of the faces.
    The exact test then confirms each hit; a ray it does not confirm (the
    mesh is not such a sphere) takes the general path.

    budget: at most this many ray-triangle tests on the general path, else
    SearchBudgetError before they are made (one huge face makes every face a
    candidate of every ray: readers of files they did not make pass a budget).
    """
    tri = np.asarray(triangles)
    if tri.ndim != 3 or tri.shape[1:] != (3, 3):
        raise ValueError(f"triangles must be (F, 3, 3), got {tri.shape}")
    d = normalize(np.asarray(dirs, dtype=np.float64).reshape(-1, 3))
    if level is not None and len(d) and tri.shape[0] == 20 * 4**level:
        return _sphere_point(tri, d, level, chunk, budget)
    return _search_point(tri, d, chunk, budget)


class SearchBudgetError(ValueError):
    """``surface_point`` would make more ray-triangle tests than its ``budget``: faces
    so large or so many in one place that the search is quadratic (a damaged file)."""


RAY_BLOCK = 1 << 16  # rays searched at a time: bounds the per-ray cell temporaries


def _search_point(
    tri: np.ndarray, d: np.ndarray, chunk: int, budget: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``surface_point`` by binning the faces, for unit directions ``d``, the rays in
    blocks of RAY_BLOCK (each ray's answer does not depend on the others)."""
    n, nf = d.shape[0], tri.shape[0]
    points = np.full((n, 3), np.nan)
    normals = np.full((n, 3), np.nan)
    face = np.full(n, -1, dtype=np.int64)
    if n == 0 or nf == 0:
        return points, face, normals

    # Bin the faces by the direction of their centroid. float32 is enough for
    # binning (the cell size gets a margin); the exact test below is float64.
    center = np.empty((nf, 3), dtype=np.float32)
    reach = 0.0
    for s in range(0, nf, chunk):  # blocks of faces bound the temporaries
        t = np.asarray(tri[s : s + chunk], dtype=np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):  # a corner at the centre
            c = t.sum(axis=1)
            c /= norm(c)[:, None]
            center[s : s + chunk] = c
            corners = t / norm(t)[..., None]
            gap = corners - c[:, None]
            far = dot(gap, gap).max(axis=1)
        far = far[np.isfinite(far)]
        if far.size:
            reach = max(reach, float(np.sqrt(far.max())))
    size = reach * 1.001 + 1e-6 if reach > 0 else 2.0
    g = max(1, min(int(2.0 / size), 4096))  # cells may be coarser, never finer, than a face
    grid = _Grid(g, 2.0 / g)
    fc = grid.cells(center)
    keys = (fc[:, 0] * g + fc[:, 1]) * g + fc[:, 2]  # each face's cell
    by_cell = np.argsort(keys, kind="stable")  # faces cell by cell, in index order in each
    sorted_faces = (by_cell, keys[by_cell])
    left = budget
    for s in range(0, n, RAY_BLOCK):
        e = min(n, s + RAY_BLOCK)
        tests = _search_block(
            tri, d[s:e], grid, sorted_faces, chunk, left, (points, face, normals), s
        )
        left = None if left is None else left - tests
    return points, face, normals


@dataclass(frozen=True)
class _Grid:
    """The search's g^3 grid over [-1, 1]^3, cells ``cell`` wide."""

    g: int
    cell: float

    def cells(self, v: np.ndarray) -> np.ndarray:
        """(n, 3) int64 cell of each point (n, 3) (NaN to the first cell)."""
        c = np.floor((np.nan_to_num(v.astype(np.float64), nan=-1.0) + 1.0) / self.cell)
        return np.clip(c, 0, self.g - 1).astype(np.int64)


_NEAR = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)])


def _search_block(
    tri: np.ndarray,
    d: np.ndarray,
    grid: _Grid,
    faces: tuple[np.ndarray, np.ndarray],
    chunk: int,
    budget: int | None,
    out: tuple[np.ndarray, np.ndarray, np.ndarray],
    at: int,
) -> int:
    """``_search_point`` for the rays ``d`` (n, 3) against the faces sorted by their
    cells (``faces``: face ids (F,) and their cell keys (F,), ascending): writes each
    hit into ``out`` (points, face, normals) at rows ``at`` + ray and returns the
    ray-triangle tests made; SearchBudgetError, before any test, when they would be
    more than ``budget``."""
    n, g = d.shape[0], grid.g
    rc = grid.cells(d)[:, None] + _NEAR[None]  # (n, 27, 3)
    inside = np.all((rc >= 0) & (rc < g), axis=2)
    rkey = np.where(inside, (rc[..., 0] * g + rc[..., 1]) * g + rc[..., 2], -2)
    sel, skey = faces
    lo = np.searchsorted(skey, rkey, side="left").reshape(-1)
    hi = np.searchsorted(skey, rkey, side="right").reshape(-1)
    counts = hi - lo
    total = int(counts.sum())
    if budget is not None and total > budget:
        raise SearchBudgetError(
            f"{total} ray-triangle tests for {n} rays over {len(tri)} faces, over the "
            f"{budget} allowed"
        )
    ray = np.repeat(np.repeat(np.arange(n), _NEAR.shape[0]), counts)
    starts = np.repeat(lo - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    cand = sel[starts + np.arange(total)]

    # Moller-Trumbore with the origin as the ray's start, in blocks of pairs.
    keep_ray, keep_face, keep_dist = [], [], []
    for s in range(0, total, chunk):
        rr, cc = ray[s : s + chunk], cand[s : s + chunk]
        hit, dist = _ray_hits(d[rr], tri[cc].astype(np.float64))
        keep_ray.append(rr[hit])
        keep_face.append(cc[hit])
        keep_dist.append(dist[hit])
    if not keep_ray:
        return total
    ray, cand, dist = np.concatenate(keep_ray), np.concatenate(keep_face), np.concatenate(keep_dist)
    if ray.size:
        order = np.lexsort((cand, -dist, ray))
        ray, cand, dist = ray[order], cand[order], dist[order]
        first = np.ones(ray.size, bool)
        first[1:] = ray[1:] != ray[:-1]
        r, f, t = ray[first], cand[first], dist[first]
        points, face, normals = out
        points[at + r] = d[r] * t[:, None]
        face[at + r] = f
        tf = tri[f].astype(np.float64)
        normals[at + r] = normalize(np.cross(tf[:, 1] - tf[:, 0], tf[:, 2] - tf[:, 0]))
    return total


def _sphere_point(
    tri: np.ndarray, d: np.ndarray, level: int, chunk: int, budget: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``surface_point`` on a displaced icosphere of ``level``: located, then confirmed."""
    face = locate(d, level)
    t3 = tri[face].astype(np.float64)
    # The located face holds the ray in exact arithmetic; float32 corners may
    # put an edge a hair to the side of it, hence the looser tolerance.
    hit, dist = _ray_hits(d, t3, eps=1e-5)
    points = d * dist[:, None]
    normals = normalize(np.cross(t3[:, 1] - t3[:, 0], t3[:, 2] - t3[:, 0]))
    if not hit.all():  # not the sphere the caller said: search for those rays
        miss = np.flatnonzero(~hit)
        points[miss], face[miss], normals[miss] = _search_point(tri, d[miss], chunk, budget)
    return points, face, normals


def slope_degrees(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Angle (n,) in degrees between surface normals (n, 3) and the radial up of points."""
    up = normalize(np.asarray(points, dtype=np.float64))
    c = np.clip(dot(up, normalize(np.asarray(normals, np.float64))), -1, 1)
    return np.degrees(fmath.arccos(c))


def latitude_degrees(dirs: np.ndarray, axis: tuple[float, float, float] = (0.0, 1.0, 0.0)):
    """Latitude (n,) in degrees of unit directions (n, 3) about the planet's ``axis``."""
    ax = normalize(np.asarray(axis, dtype=np.float64)[None])[0]
    return np.degrees(fmath.arcsin(np.clip(dot(normalize(dirs), ax), -1.0, 1.0)))


@dataclass(frozen=True)
class SiteRules:
    """Which sites a ground layer keeps (``select``; a preset's section converts to it:
    ``layers.ground.Scatter.rules()``). height: band of height above sea level
    (terrain height units); max_slope: degrees; latitude: band of |latitude|,
    degrees; moisture: band of the moisture field (-1..1: any); density: the
    probability of keeping a site that passes; count: at most this many, or None;
    clusters: the frequency (cells per planet radius) of a noise that gathers the
    kept sites into patches (``cluster_weight``), or None for the even spread."""

    height: tuple[float, float] = (0.02, 1.0)
    max_slope: float = 30.0
    latitude: tuple[float, float] = (0.0, 90.0)
    moisture: tuple[float, float] = (-1.0, 1.0)
    density: float = 1.0
    count: int | None = None
    clusters: float | None = None


@dataclass(frozen=True)
class CloudCover:
    """Where clouds float (``place_clouds``; ``layers.clouds.CloudLayer.cover()``), lengths
    in planet radii: spacing, the least chord between cloud centres on the unit
    sphere; coverage, the share of sites with a cloud; radius, the shell; size,
    the cloud length at scale factor 1."""

    spacing: float = 0.3
    coverage: float = 0.45
    radius: float = 1.22
    size: float = 0.16


def select(
    dirs: np.ndarray,
    points: np.ndarray,
    normals: np.ndarray,
    heights: np.ndarray,
    rules: SiteRules,
    rng: np.random.Generator,
    *,
    sea_level: float = 0.0,
    sea_radius: float | None = None,
    moisture: np.ndarray | None = None,
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0),
    weight: np.ndarray | None = None,
) -> np.ndarray:
    """Indices (m,) int64, ascending, of the candidates that pass ``rules``.

    rules: a ground layer's SiteRules (validated in its preset section). Heights
    are in the terrain's height units (-1 deepest .. 1
    highest, sea level ``sea_level``), angles in degrees: ``height`` is the
    band of height above sea level (its low end kept strictly above 0, so
    nothing stands under water); ``max_slope`` the largest angle between the
    surface normal and the radial up; ``latitude`` the band of |latitude|
    about ``axis``; ``moisture`` the band of the moisture field (the full
    range (-1, 1) disables the test); ``density`` the probability of keeping
    a candidate that passes; ``count`` at most this many survivors (a random
    subset), or None.

    dirs: (n, 3) unit candidate directions. points, normals: (n, 3) their
    hits on the exported surface (``surface_point``; NaN rows are dropped).
    heights: (n,) terrain height at dirs (the preset's height function).
    sea_radius: if given, the surface point must also lie farther than this
    from the centre (above the ocean sphere the bake exports).
    moisture: (n,) field in [-1, 1], needed when ``rules.moisture`` restricts.
    weight: (n,) in [0, 1] multiplies ``density`` per candidate (a cluster noise,
    ``cluster_weight``), or None.
    rng: draws one uniform per candidate (thinning) and, with ``count``, one
    permutation of the survivors, whatever the other rules decide.
    """
    n = dirs.shape[0]
    pts = np.asarray(points, dtype=np.float64)
    nrm = np.asarray(normals, dtype=np.float64)
    keep = np.all(np.isfinite(pts), axis=1) & np.all(np.isfinite(nrm), axis=1)
    above = np.asarray(heights, dtype=np.float64) - sea_level
    keep &= (above > 0.0) & (above >= rules.height[0]) & (above <= rules.height[1])
    if sea_radius is not None:
        keep &= dot(pts, pts) > sea_radius * sea_radius
    with np.errstate(invalid="ignore"):
        keep &= slope_degrees(np.where(keep[:, None], pts, 1.0), nrm) <= rules.max_slope
    lat = np.abs(latitude_degrees(dirs, axis))
    keep &= (lat >= rules.latitude[0]) & (lat <= rules.latitude[1])
    if rules.moisture != (-1.0, 1.0):
        if moisture is None:
            raise ValueError("rules.moisture restricts the band but no moisture field was given")
        m = np.asarray(moisture, dtype=np.float64)
        keep &= (m >= rules.moisture[0]) & (m <= rules.moisture[1])
    keep_p = rules.density if weight is None else rules.density * np.asarray(weight, np.float64)
    keep &= rng.uniform(size=n) < keep_p
    idx = np.flatnonzero(keep)
    if rules.count is not None:
        order = rng.permutation(idx.size)
        if idx.size > rules.count:
            idx = np.sort(idx[order[: rules.count]])
    return idx


@dataclass(frozen=True)
class InstanceRules:
    """How each placed asset is posed (assets: base at the origin, up +Y, height 1).

    align: "radial" (trees: upright, along the planet's radius) or "normal"
        (rocks: on the surface's face normal).
    size: instance height in planet units at scale factor 1.
    scale_jitter: range of the random scale factor (uniform).
    sink: the base goes this fraction of the instance height below the surface.
    footprint: base radius in local units; radially aligned assets on a
        slope sink a further footprint * tan(slope) so no edge floats.
    prototype_weights: relative frequency of each prototype, or None (uniform).
    """

    align: Literal["radial", "normal"] = "radial"
    size: float = 0.02
    scale_jitter: tuple[float, float] = (0.8, 1.2)
    sink: float = 0.002
    footprint: float = 0.05
    prototype_weights: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.align not in ("radial", "normal"):
            raise ValueError(f"align must be 'radial' or 'normal', got {self.align!r}")
        check_range("scale_jitter", self.scale_jitter, 0.0, 100.0)
        if self.size <= 0 or self.sink < 0 or self.footprint < 0:
            raise ValueError("size must be positive, sink and footprint >= 0")


def instance_transforms(
    points: np.ndarray,
    normals: np.ndarray,
    rules: InstanceRules,
    rng: np.random.Generator,
    prototypes: int,
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0),
    size: np.ndarray | None = None,
    group: np.ndarray | None = None,
) -> Instances:
    """Instances standing on ``points`` (n, 3) with surface ``normals`` (n, 3).

    size: (n,) factors on ``rules.size`` per instance, or None; group: (n,) int,
    each instance's prototype set: its prototype index is ``group * prototypes``
    plus the one drawn (None: set 0).
    Draws, in this order: n scale factors, n yaws, n prototype indices.
    """
    pts = np.asarray(points, dtype=np.float64)
    nrm = normalize(np.asarray(normals, dtype=np.float64))
    n = int(pts.shape[0])
    radial = normalize(pts)
    up = radial if rules.align == "radial" else nrm
    scale = rules.size * rng.uniform(rules.scale_jitter[0], rules.scale_jitter[1], size=n)
    if size is not None:
        scale = scale * np.asarray(size, np.float64)
    yaw = rng.uniform(0.0, 2.0 * math.pi, size=n)
    protos = pick_prototypes(n, prototypes, rng, rules.prototype_weights)
    if group is not None:
        protos = protos + np.asarray(group, protos.dtype) * prototypes
    cos = np.clip(dot(up, nrm), 1e-3, 1.0)
    tilt = np.sqrt(1.0 - cos * cos) / cos  # tan of the angle between the up and the face
    sink = scale * (rules.sink + rules.footprint * tilt)
    return make_instances(
        pts - up * sink[:, None],
        orient(up, yaw, np.asarray(axis, dtype=np.float64)),
        np.repeat(scale[:, None], 3, axis=1),
        protos,
    )


def moisture_field(
    dirs: np.ndarray, seed: int, name: str = "moisture", params: FractalParams | None = None
) -> np.ndarray:
    """Moisture (n,) float64 in [-1, 1]: fBm of unit ``dirs`` (n, 3).

    The permutation comes from ``rng.permutation(seed, name)`` like the
    terrain's layers, so the field is the same on every machine.
    """
    p = FractalParams(octaves=4, frequency=1.5) if params is None else params
    return fbm(np.asarray(dirs, dtype=np.float64), permutation(seed, name), p)


def cluster_weight(dirs: np.ndarray, frequency: float, seed: int, name: str) -> np.ndarray:
    """The keep weight (n,) float64 in [0, 1] of a clustered layer at unit ``dirs`` (n, 3).

    A 3-octave fBm of ``frequency`` cells per planet radius (the permutation
    ``rng.permutation(seed, name, "clusters")``) through a smoothstep from -0.05 to
    0.3: about a third of the surface holds patches of full density, fading at
    their rims, the rest stays bare (an fBm's values cluster around 0).
    """
    f = fbm(
        np.asarray(dirs, np.float64),
        permutation(seed, name, "clusters"),
        FractalParams(octaves=3, frequency=frequency),
    )
    t = np.clip((f + 0.05) / 0.35, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def near_any(queries: np.ndarray, points: np.ndarray, distance: float) -> np.ndarray:
    """Which ``queries`` (n, 3) lie closer than ``distance`` to any of ``points`` (m, 3).

    Returns (n,) bool; NaN queries are never near. A uniform grid of cells at
    least twice ``distance`` wide holds the points (sorted by cell key); a point
    within ``distance`` of a query lies in the query's own cell or, along each
    axis, the neighbour on the side the query is nearer to: 8 cells per query.
    Every pair found is measured exactly (float64, straight-line distance):
    array work of O((n + m) log m) plus the pairs, no loop over points.
    """
    q = np.asarray(queries, np.float64).reshape(-1, 3)
    p = np.asarray(points, np.float64).reshape(-1, 3)
    out = np.zeros(q.shape[0], bool)
    finite = np.all(np.isfinite(q), axis=1)
    if distance <= 0 or p.shape[0] == 0 or not finite.any():
        return out
    qi = np.flatnonzero(finite)
    qf = q[qi]
    lo = np.minimum(p.min(axis=0), qf.min(axis=0))
    span = float((np.maximum(p.max(axis=0), qf.max(axis=0)) - lo).max())
    # Wider cells stay exact; 2**20 per axis keeps the keys in int64.
    cell = max(2.0 * float(distance), span / float(1 << 20), 1e-300)
    dim = int(span / cell) + 3  # one empty cell of margin on each side

    def key(c: np.ndarray) -> np.ndarray:
        return (c[..., 0] * dim + c[..., 1]) * dim + c[..., 2]

    pkey = key(np.floor((p - lo) / cell).astype(np.int64) + 1)
    order = np.argsort(pkey, kind="stable")
    skey = pkey[order]
    t = (qf - lo) / cell
    own = np.floor(t).astype(np.int64) + 1
    side = np.where(t - (own - 1) < 0.5, -1, 1)  # the nearer neighbour on each axis
    corners = np.array([(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    qkey = key(own[:, None, :] + corners[None] * side[:, None, :]).reshape(-1)  # (n * 8,)
    start = np.searchsorted(skey, qkey, side="left")
    counts = np.searchsorted(skey, qkey, side="right") - start
    total = int(counts.sum())
    if total == 0:
        return out
    owner = np.repeat(np.repeat(np.arange(qf.shape[0]), corners.shape[0]), counts)
    first = np.repeat(start - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    cand = order[first + np.arange(total)]
    gap = qf[owner] - p[cand]
    close = dot(gap, gap) < float(distance) * float(distance)
    out[qi[owner[close]]] = True
    return out


def scatter(
    triangles: np.ndarray,
    height_fn: Callable[[np.ndarray], np.ndarray],
    rules: SiteRules,
    pose: InstanceRules,
    seed: int,
    name: str,
    *,
    spacing: float,
    prototypes: int,
    sea_level: float = 0.0,
    sea_radius: float | None = None,
    moisture_fn: Callable[[np.ndarray], np.ndarray] | None = None,
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0),
    level: int | None = None,
    face_ok: np.ndarray | None = None,
    avoid: np.ndarray | None = None,
    taken: np.ndarray | None = None,
    clearance: float = 0.0,
    face_size: np.ndarray | None = None,
    face_group: np.ndarray | None = None,
) -> Instances:
    """One layer of instances on the mesh ``triangles`` (F, 3, 3).

    face_ok: (F,) bool, the faces of ``triangles`` instances may stand on (a
    layer's biomes), or None: any. avoid: (W, 3, 3) triangles (rivers, lakes) no
    instance may stand under or over, or None. taken: (T, 3) positions of the
    instances already placed by other layers, or None; no site closer than
    ``clearance`` (the triangles' units) to one of them is kept (``near_any``).
    With ``rules.clusters`` the density follows ``cluster_weight`` of the stream name.
    face_size: (F,) factors on ``pose.size`` by the face an instance stands on, and
    face_group: (F,) int its prototype set (``instance_transforms``), or None.

    level: the icosphere level of ``triangles`` when they are a planet LOD
    (see ``surface_point``): the same faces (a ray along an edge may take
    the other one of its two), found faster.

    Poisson sites at chord ``spacing`` (unit sphere), their hits on the mesh,
    ``height_fn(dirs (n, 3)) -> (n,)`` heights, the rules, the poses. Streams:
    ``generator(seed, name, "sites" | "select" | "pose")``.
    """
    dirs = poisson_sphere(spacing, generator(seed, name, "sites"))
    points, face, normals = surface_point(triangles, dirs, level=level)
    heights = np.asarray(height_fn(dirs), dtype=np.float64)
    moist = None if moisture_fn is None else moisture_fn(dirs)
    ok = np.ones(len(dirs), bool)
    if face_ok is not None:
        ok &= (face >= 0) & face_ok[np.maximum(face, 0)]
    if avoid is not None and len(avoid):
        _, wet, _ = surface_point(avoid, dirs)
        ok &= wet < 0
    if taken is not None and clearance > 0:
        ok &= ~near_any(np.where(ok[:, None], points, np.nan), taken, clearance)
    if not ok.all():
        # NaN rows are dropped by select, which draws its numbers all the same: a
        # layer's biomes or the water never move another site's draws.
        points = np.where(ok[:, None], points, np.nan)
    keep = select(
        dirs,
        points,
        normals,
        heights,
        rules,
        generator(seed, name, "select"),
        sea_level=sea_level,
        sea_radius=sea_radius,
        moisture=moist,
        axis=axis,
        weight=None if rules.clusters is None else cluster_weight(dirs, rules.clusters, seed, name),
    )
    where = np.maximum(face[keep], 0)
    return instance_transforms(
        points[keep],
        normals[keep],
        pose,
        generator(seed, name, "pose"),
        prototypes,
        axis,
        size=None if face_size is None else face_size[where],
        group=None if face_group is None else face_group[where],
    )


def place_clouds(
    params: CloudCover,
    seed: int,
    prototypes: int,
    terrain_top: float,
    *,
    planet_radius: float = 1.0,
    name: str = "clouds",
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0),
    noise: FractalParams = CLOUD_NOISE,
    clearance: float = 0.04,
    altitude_jitter: float = 0.03,
    scale_jitter: tuple[float, float] = (0.7, 1.0),
    yaw_jitter: float = 25.0,
    prototype_weights: tuple[float, ...] | None = None,
) -> Instances:
    """Cloud instances: bottoms on the shell, local up radial, long axis east-ish.

    params: CloudCover (lengths in planet radii): ``spacing`` least chord between
    cloud centres on the unit sphere; ``coverage`` the share of sites that get
    a cloud, those where the coverage noise ``noise`` is highest (weather
    systems); ``radius`` the shell, raised to ``terrain_top + clearance`` if
    lower; ``size`` the cloud length at scale factor 1. planet_radius: scene units per planet radius
    (multiplies radius, size, clearance and altitude_jitter, the rise above
    the shell). terrain_top: the highest altitude of the terrain, scene units.
    scale_jitter: range of the random scale factor; yaw_jitter: degrees a
    cloud's long axis strays from local east; prototype_weights: relative
    frequency of each prototype, or None. Streams: ``generator(seed, name,
    "sites" | "pose")``; the coverage noise uses ``permutation(seed, name, "coverage")``.
    """
    p = params
    r = planet_radius
    dirs = poisson_sphere(p.spacing, generator(seed, name, "sites"))
    cover = fbm(dirs, permutation(seed, name, "coverage"), noise)
    m = int(round(p.coverage * dirs.shape[0]))
    keep = np.sort(np.argsort(-cover, kind="stable")[:m])
    dirs = dirs[keep]
    g = generator(seed, name, "pose")
    n = int(dirs.shape[0])
    shell = max(p.radius * r, terrain_top + clearance * r)
    radius = shell + altitude_jitter * r * g.uniform(size=n)
    scale = p.size * r * g.uniform(scale_jitter[0], scale_jitter[1], size=n)
    yaw = np.radians(yaw_jitter) * g.uniform(-1.0, 1.0, size=n)
    protos = pick_prototypes(n, prototypes, g, prototype_weights)
    return make_instances(
        dirs * radius[:, None],
        orient(dirs, yaw, np.asarray(axis, dtype=np.float64)),
        np.repeat(scale[:, None], 3, axis=1),
        protos,
    )
