"""Rivers, lakes and biomes as the files hold them (issue 23): the rules ``check`` keeps.

Everything is read from the files, never the preset:

- a river ribbon (role ``river``) is two triangles per segment, (a b c) (a c d), a b
  the upstream cross-section and c d the downstream one, wound counter-clockwise
  from outside; its ``_FLOW`` attribute (USD ``primvars:flow``) gives each corner
  its cross-section's distance to the river's mouth in planet radii, 0 at the
  mouth. The flow's direction is read from ``_FLOW`` and the two triangles of a
  segment are paired by their shared diagonal (c, a), so welding, reordering and
  quantisation keep every rule checkable. Rules: the section centres never rise
  along the flow beyond ``FLOW_TOLERANCE`` of the planet radius (float32 rounding;
  plus half a grid step for quantised positions); a river stops only at its mouth
  (_FLOW 0), and every mouth is over ground under the sea level or over a lake.
- a lake (role ``lake``; its faces joined by shared corners) is flat: all its
  corners at one radius within the same tolerance; and inside its basin: the
  ground under its outline (edges of one lake face) at or above its level, and
  under some corner below it (it holds water).
- nothing placed on the ground (role ground: every decoration layer's instances,
  GPU-instanced or plain nodes) stands over a river or a lake.
- every ``_BIOME`` value (USD ``primvars:biome``) is an index into the names its
  mesh carries (``extras.biomes``; USD customData ``biomes``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..assets.placement import surface_point
from . import geometry as geo
from .runner import Emit, fmt_point

# How far a river's surface may rise along its flow, and a lake's corners differ in
# radius, as a fraction of the planet radius: float32 rounding of the positions.
FLOW_TOLERANCE = 1e-5


@dataclass(frozen=True)
class Soup:
    """One water mesh as the checks read it: corners (m, 3, 3) float64 in scene
    space, flow (m, 3) float64 or None, and the element its messages name."""

    name: str
    element: str
    corners: np.ndarray
    flow: np.ndarray | None = None


@dataclass(frozen=True)
class Ground:
    """The planet's LOD0 surface: its triangles (F, 3, 3) in scene space; sea: the sea
    level radius (None when unknown); radius: the planet's; slack: extra tolerance in
    scene units (quantisation)."""

    triangles: np.ndarray
    sea: float | None
    radius: float
    slack: float = 0.0

    @property
    def tolerance(self) -> float:
        """How far two radii read from the files may differ for the same value."""
        return FLOW_TOLERANCE * self.radius + 2 * self.slack

    def under(self, directions: np.ndarray) -> np.ndarray:
        """(k,) the ground's radius along each direction (NaN where none): the ray's hit
        on the planet (``check.geometry.ground_radius``)."""
        return geo.ground_radius(self.triangles, directions)


def corner_ids(corners: np.ndarray) -> np.ndarray:
    """(m, 3) int64: corners at the same float32 position get the same id."""
    rows = np.ascontiguousarray(corners.reshape(-1, 3).astype(np.float32))
    keys = rows.view(np.dtype((np.void, 12))).reshape(-1)
    _, inverse = np.unique(keys, return_inverse=True)
    return inverse.reshape(-1, 3).astype(np.int64)


def _over_water(water: Sequence[Soup], directions: np.ndarray, inset: float = 0.0) -> np.ndarray:
    """(k,) bool: the ray along each direction meets a water triangle (each shrunk
    towards its centroid by ``inset``, scene units: quantisation moves the edges)."""
    hit = np.zeros(len(directions), bool)
    if not len(directions):
        return hit
    for soup in water:
        corners = soup.corners
        if not len(corners):
            continue
        if inset > 0:
            mid = corners.mean(axis=1, keepdims=True)
            reach = geo.radii((corners - mid).reshape(-1, 3)).reshape(-1, 3, 1)
            keep = np.clip(1.0 - inset / np.maximum(reach, 1e-30), 0.0, 1.0)
            corners = mid + (corners - mid) * keep
        _, face, _ = surface_point(corners, directions, budget=geo.SEARCH_BUDGET)
        hit |= face >= 0
    return hit


def check_rivers(river: Soup, lakes: Sequence[Soup], ground: Ground, emit: Emit) -> None:
    """The river soup descends along its ``flow``, never stops short and ends in the
    sea or a lake (module docstring)."""
    if river.flow is None:
        emit(
            river.element,
            f"{river.name}: no _FLOW attribute; expected each river corner's distance to "
            "its mouth, which gives the flow's direction",
        )
        return
    c, f = river.corners, river.flow
    m = len(c)
    if not m:
        return
    ids = corner_ids(c)
    e01, e12, e02 = f[:, 0] == f[:, 1], f[:, 1] == f[:, 2], f[:, 0] == f[:, 2]
    odd = np.select([e01 & ~e12, e12 & ~e01, e02 & ~e01], [2, 0, 1], -1)
    bad = np.flatnonzero(odd < 0)
    if len(bad):
        emit(
            river.element,
            f"{river.name}: {len(bad)} of {m} triangles are not two corners of one "
            f"cross-section and one of the next (first, triangle {bad[0]}: _FLOW "
            f"{', '.join(f'{x:.6g}' for x in f[bad[0]])}); expected ribbon segments",
        )
        return
    rows = np.arange(m)
    pair = np.stack([(odd + 1) % 3, (odd + 2) % 3], axis=1)
    nxt = pair[:, 0]
    pair_flow = f[rows, pair[:, 0]]
    odd_flow = f[rows, odd]
    upper = pair_flow > odd_flow  # (a b c): the upstream section and c
    n_ids = int(ids.max()) + 1
    a_id, b_id = ids[rows, pair[:, 0]], ids[rows, pair[:, 1]]
    section = np.minimum(a_id, b_id) * n_ids + np.maximum(a_id, b_id)
    centre = 0.5 * (c[rows, pair[:, 0]] + c[rows, pair[:, 1]])
    height = geo.radii(centre)
    # (a b c) keys its diagonal as (odd c, next a), (a c d) as (next c, odd a).
    diag = np.where(
        upper, ids[rows, odd] * n_ids + ids[rows, nxt], ids[rows, nxt] * n_ids + ids[rows, odd]
    )
    ups, downs = np.flatnonzero(upper), np.flatnonzero(~upper)
    order = np.argsort(diag[ups], kind="stable")
    keys = diag[ups][order]
    at = np.clip(np.searchsorted(keys, diag[downs]), 0, max(len(keys) - 1, 0))
    found = np.zeros(len(downs), bool)
    if len(keys):
        found = keys[at] == diag[downs]
    paired = np.zeros(len(ups), bool)
    paired[order[at[found]]] = True
    lone = int((~found).sum() + (~paired).sum())
    if lone:
        emit(
            river.element,
            f"{river.name}: {lone} triangles have no partner sharing their diagonal; "
            "expected each segment as two triangles (a b c) (a c d)",
        )
    down_t = downs[found]
    up_t = ups[order][at[found]]
    tol = ground.tolerance
    rise = height[down_t] - height[up_t]
    risen = np.flatnonzero(rise > tol)
    if len(risen):
        k = risen[np.argmax(rise[risen])]
        emit(
            river.element,
            f"{river.name}: {len(risen)} of {len(up_t)} segments rise along the flow, "
            f"the most by {rise[k]:.4g} (from radius {height[up_t[k]]:.6g} to "
            f"{height[down_t[k]]:.6g}, at {fmt_point(centre[down_t[k]])}); expected the "
            f"water never to rise by more than {tol:.4g}",
        )
    # A downstream section is either the mouth (flow 0) or some segment's upstream one.
    starts = np.unique(section[ups])
    inner = downs[pair_flow[downs] > 0]
    short = inner[~np.isin(section[inner], starts)]
    if len(short):
        k = short[0]
        emit(
            river.element,
            f"{river.name}: {len(short)} rivers stop short of their mouth, the first at "
            f"{fmt_point(centre[k])}, {pair_flow[k]:.6g} radii from it; expected every "
            "river to run on to the sea or a lake",
        )
    mouth = downs[pair_flow[downs] == 0]
    if not len(mouth):
        return
    dirs = centre[mouth]
    ground_r = ground.under(dirs)
    wet = np.zeros(len(mouth), bool)
    if ground.sea is not None:
        wet = np.isfinite(ground_r) & (ground_r <= ground.sea + tol)
    if not wet.all():
        wet[~wet] = _over_water(lakes, dirs[~wet])
    dry = np.flatnonzero(~wet)
    if len(dry):
        k = dry[0]
        sea = f"the sea level radius {ground.sea:.6g}" if ground.sea is not None else "no sea"
        emit(
            river.element,
            f"{river.name}: {len(dry)} of {len(mouth)} rivers end on dry land, the first "
            f"at {fmt_point(dirs[k])} where the ground is at radius {ground_r[k]:.6g} "
            f"({sea}) and no lake is; expected every river to end in the sea or a lake",
        )


def lake_labels(ids: np.ndarray) -> np.ndarray:
    """(m,) the lake of each face: faces joined by shared corners, numbered in order
    of each component's smallest corner id (``_native.hydro.components`` over the
    faces' edges: O(m) whatever the ids' order, which a file chooses)."""
    from .._native import hydro

    n = int(ids.max()) + 1 if ids.size else 0
    if not n:
        return np.zeros(0, np.int64)
    a, b = ids.reshape(-1), ids[:, [1, 2, 0]].reshape(-1)
    source, target = np.concatenate([a, b]), np.concatenate([b, a])
    order = np.argsort(source, kind="stable")
    offsets = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(source, minlength=n), out=offsets[1:])
    label = hydro.components(offsets, target[order], np.ones(n, np.uint8))
    return label[ids[:, 0]]


def check_lakes(lake: Soup, ground: Ground, emit: Emit) -> None:
    """Each lake flat at one radius and held by its basin (module docstring)."""
    c = lake.corners
    if not len(c):
        return
    ids = corner_ids(c)
    label = lake_labels(ids)
    names, face_lake = np.unique(label, return_inverse=True)
    r = geo.radii(c.reshape(-1, 3)).reshape(-1, 3)
    count = len(names)
    lo = np.full(count, np.inf)
    hi = np.full(count, -np.inf)
    np.minimum.at(lo, face_lake, r.min(axis=1))
    np.maximum.at(hi, face_lake, r.max(axis=1))
    tol = ground.tolerance
    tilted = np.flatnonzero(hi - lo > tol)
    if len(tilted):
        k = tilted[np.argmax((hi - lo)[tilted])]
        emit(
            lake.element,
            f"{lake.name}: {len(tilted)} of {count} lakes are not flat, the worst spanning "
            f"radius {lo[k]:.6g}..{hi[k]:.6g}; expected one level within {tol:.4g}",
        )
    level = 0.5 * (lo + hi)
    # The outline: edges of one lake face only (both directions counted as one edge).
    e = np.stack([ids[:, [0, 1]], ids[:, [1, 2]], ids[:, [2, 0]]], axis=1).reshape(-1, 2)
    n = int(ids.max()) + 1
    key = np.minimum(e[:, 0], e[:, 1]) * n + np.maximum(e[:, 0], e[:, 1])
    uniq, counts = np.unique(key, return_counts=True)
    once = np.isin(key, uniq[counts == 1]).reshape(-1, 3)
    corner_of = np.stack([np.arange(3), (np.arange(3) + 1) % 3], axis=1)  # each edge's corners
    on_outline = np.zeros((len(c), 3), bool)
    for k in range(3):
        on_outline[:, corner_of[k, 0]] |= once[:, k]
        on_outline[:, corner_of[k, 1]] |= once[:, k]
    corner_lake = np.repeat(face_lake, 3)
    points = c.reshape(-1, 3)
    under = ground.under(points)
    below = np.isfinite(under) & (under < level[corner_lake] - tol)
    shore = on_outline.reshape(-1) & below
    if shore.any():
        spilt = np.unique(corner_lake[shore])
        k = np.flatnonzero(shore)[np.argmax((level[corner_lake] - under)[shore])]
        emit(
            lake.element,
            f"{lake.name}: {len(spilt)} of {count} lakes spill over their basin, the worst "
            f"at {fmt_point(points[k])}, its shore's ground at radius {under[k]:.6g} under "
            f"the level {level[corner_lake[k]]:.6g}; expected the ground at the outline at "
            "or above the lake's level",
        )
    holds = np.zeros(count, bool)
    np.logical_or.at(holds, corner_lake, np.isfinite(under) & (under < level[corner_lake]))
    dry = np.flatnonzero(~holds)
    if len(dry):
        emit(
            lake.element,
            f"{lake.name}: {len(dry)} of {count} lakes stand on no lower ground, the first "
            f"at level {level[dry[0]]:.6g}; expected each lake's ground below its level "
            "somewhere (it fills a depression)",
        )


def check_clear(
    placed: Sequence[tuple[str, str, np.ndarray]],
    water: Sequence[Soup],
    emit: Emit,
    slack: float = 0.0,
) -> None:
    """Nothing on the ground stands over a river or a lake: ``placed`` (name, element,
    bases (k, 3) scene space) per decoration layer's node; ``slack``: how far
    quantisation may have moved the water's edges (scene units)."""
    for name, element, bases in placed:
        if not len(bases):
            continue
        wet = np.flatnonzero(_over_water(water, bases, 2 * slack))
        if len(wet):
            emit(
                element,
                f"{name}: {len(wet)} of {len(bases)} instances stand in a river or a lake, "
                f"the first at {fmt_point(bases[wet[0]])}; expected nothing placed in water",
            )


def check_biome_values(
    name: str, element: str, values: np.ndarray, names: object, emit: Emit
) -> None:
    """Every biome index of a mesh is one of its names."""
    if not isinstance(names, list) or not all(isinstance(x, str) for x in names):
        emit(
            element,
            f"{name}: the biome names are missing or not a list of strings; expected the names of its biome indices",
        )
        return
    v = np.asarray(values).reshape(-1).astype(np.int64)
    bad = np.flatnonzero((v < 0) | (v >= len(names)))
    if len(bad):
        emit(
            element,
            f"{name}: {len(bad)} biome values name no biome, the first {int(v[bad[0]])} at "
            f"element {bad[0]}; expected indices below the {len(names)} names "
            f"({', '.join(names[:4])}{', ...' if len(names) > 4 else ''})",
        )
