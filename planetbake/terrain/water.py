"""Rivers and lakes on the mesh graph of the finest level (the preset's ``rivers``).

Lakes are where the priority-flood's filled surface stands above the ground: connected
components of W > h, each exactly flat at its spill level (depressions smaller than
``min_lake`` are filled into the ground instead, and with ``lakes: false`` all are).
Rivers run where the accumulated area (each vertex's share of the surface, times the
climate's moisture when there is one) passes ``threshold``, from their heads to the sea
or a lake, along the flood's receivers; they are ribbons on the surface that widen with
the square root of the area (Leopold's hydraulic geometry), their cross-sections never
rising downstream. ``carve`` cuts the rivers' beds into the finest level first. Every
change is to the finest level's vertices, so the coarser LODs, prefixes of them, stay
exactly nested.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.mesh import TriMesh, face_normals, make_mesh
from .erosion import Flow, Surface, accumulate, flood


@dataclass(frozen=True)
class RiverParams:
    """The preset's ``rivers`` (``Rivers.params()``); lengths in planet radii, areas as
    shares of the planet's surface. threshold: the area (times precipitation) that
    makes a river; width, max_width: a river's width at the threshold and at most;
    lift: how far a ribbon stands above the ground; carve: the depth a river cuts
    into the finest level at the threshold (0: none); lakes: whether depressions
    hold lakes (else they are filled); min_lake: smaller ones are filled."""

    threshold: float = 0.0005
    width: float = 0.003
    max_width: float = 0.012
    lift: float = 0.0005
    carve: float = 0.0
    lakes: bool = True
    min_lake: float = 1e-3


@dataclass(frozen=True, eq=False)
class Water:
    """Rivers and lakes of one planet (``rivers``).

    altitude: (V,) the finest level's altitudes after filling small depressions and
    carving; level: (V,) the water surface (W; the ground where dry); lake: (V,)
    int64 lake of each vertex (-1 dry); river: (V,) bool; recv: (V,) receivers;
    acc: (V,) accumulated area share; rivers, lakes: the meshes (None when empty);
    heads: the number of rivers (their heads); length: total river length in
    planet radii; lake_count; lake_area: planet radii squared.
    """

    altitude: np.ndarray
    level: np.ndarray
    lake: np.ndarray
    river: np.ndarray
    recv: np.ndarray
    acc: np.ndarray
    rivers: TriMesh | None
    lakes: TriMesh | None
    heads: int
    length: float
    lake_count: int
    lake_area: float


def _lakes(
    s: Surface, flow: Flow, alt: np.ndarray, min_vertices: float, keep: bool
) -> tuple[np.ndarray, np.ndarray]:
    """(altitudes with small or unwanted depressions filled, lake label (V,))."""
    from .._native import hydro

    wet = (flow.W > alt) & ~flow.sea
    label = hydro.components(*s.graph, np.ascontiguousarray(wet, np.uint8))
    if not keep:
        return np.where(wet, flow.W, alt), np.full(len(alt), -1, np.int64)
    sizes = np.bincount(label[wet], minlength=max(int(label.max()) + 1, 1))
    small = wet & (sizes[np.maximum(label, 0)] < min_vertices)
    alt = np.where(small, flow.W, alt)
    big = np.flatnonzero(sizes >= min_vertices)
    renumber = np.full(len(sizes) + 1, -1, np.int64)
    renumber[big] = np.arange(len(big))
    return alt, np.where(wet & ~small, renumber[np.maximum(label, 0)], -1)


def _lake_mesh(
    unit: np.ndarray, faces: np.ndarray, W: np.ndarray, lake: np.ndarray
) -> tuple[TriMesh | None, float]:
    """The lake soup: every face with a lake corner, all its corners at that lake's
    level (a flat plane the shore rises through). (mesh or None, area in radii^2
    before scaling)."""
    wet = lake[faces] >= 0
    has = np.flatnonzero(wet.any(axis=1))
    if has.size == 0:
        return None, 0.0
    f = faces[has]
    level = np.where(wet[has], W[f], -np.inf).max(axis=1)
    corners = unit[f] * level[:, None, None]  # (k, 3, 3)
    positions = corners.reshape(-1, 3)
    tri = np.arange(len(positions), dtype=np.int64).reshape(-1, 3)
    normals = face_normals(positions, tri)
    e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    nx = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    ny = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    nz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    area = float((0.5 * np.sqrt(nx * nx + nz * nz + ny * ny)).sum())
    return make_mesh(positions, np.repeat(normals, 3, axis=0)), area


def _main_donors(river: np.ndarray, recv: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """(V,) each vertex's river donor of the largest area (ties: the lowest id), -1 if none."""
    donor = np.full(len(recv), -1, np.int64)
    v = np.flatnonzero(river)
    v = v[recv[v] != v]
    if v.size:
        order = np.lexsort((v, -acc[v], recv[v]))
        v = v[order]
        t = recv[v]
        first = np.ones(len(v), bool)
        first[1:] = t[1:] != t[:-1]
        donor[t[first]] = v[first]
    return donor


def mouth_distance(river: np.ndarray, recv: np.ndarray, step: np.ndarray) -> np.ndarray:
    """(V,) how far each river vertex is from its river's mouth along ``recv``, the
    sum of its segments' ``step`` (V,) down to the first vertex that is no river's
    (the sea, a lake: 0 there and at every other non-river vertex). Pointer
    jumping: each round doubles the reach, so rounds are log2 of the longest river."""
    n = len(recv)
    dist = np.where(river, step, 0.0)
    up = np.where(river, recv, np.arange(n))
    for _ in range(64):
        if (up[up] == up).all():
            break
        dist, up = dist + dist[up], up[up]
    return dist


def rivers(
    s: Surface,
    alt: np.ndarray,
    sea_alt: float,
    radius: float,
    params: RiverParams,
    precipitation: np.ndarray | None = None,
) -> Water:
    """Lakes and rivers of altitudes ``alt`` (V,) scene units on the finest level
    (unit vertices (V, 3), faces (m, 3), graph ``g``); precipitation (V,) 0..1 or
    None (1 everywhere) weighs each vertex's area."""
    from .._native import hydro

    unit, faces = s.unit, s.faces
    weights = s.areas if precipitation is None else s.areas * precipitation
    min_vertices = params.min_lake / float(s.areas.mean()) if len(s.areas) else 1.0
    alt = np.array(alt, dtype=np.float64)
    flow = flood(s, alt, sea_alt)
    alt, lake = _lakes(s, flow, alt, min_vertices, params.lakes)
    if params.carve > 0:
        acc = accumulate(flow, weights)
        river = (lake < 0) & ~flow.sea & (acc >= params.threshold)
        depth = params.carve * radius * np.sqrt(np.maximum(acc, 0) / params.threshold)
        floor = sea_alt + 1e-6 * radius
        carved = np.maximum(alt - np.minimum(depth, 4 * params.carve * radius), floor)
        alt = np.where(river, np.minimum(alt, carved), alt)
        flow = flood(s, alt, sea_alt)
        alt, lake = _lakes(s, flow, alt, min_vertices, params.lakes)
    flow = flood(s, alt, sea_alt)  # the ground as it is now: W = alt but in lakes
    wet = (flow.W > alt) & ~flow.sea  # only the lakes kept are left
    lake = hydro.components(*s.graph, np.ascontiguousarray(wet, np.uint8))
    acc = accumulate(flow, weights)
    recv = flow.recv
    river = (lake < 0) & ~flow.sea & (acc >= params.threshold) & (recv != np.arange(len(alt)))
    # Section altitudes: the water surface plus a lift that clears the banks, never
    # rising downstream (a cumulative maximum taken from the sea upwards).
    steep = hydro.steepness(*s.graph, s.lengths, alt, radius)
    width = np.clip(
        params.width * radius * np.sqrt(np.maximum(acc, 0) / params.threshold),
        params.width * radius,
        params.max_width * radius,
    )
    lift = params.lift * radius + 0.5 * width * steep
    section = np.where(flow.sea, np.maximum(flow.W, sea_alt) + params.lift * radius, flow.W)
    section = np.where(lake >= 0, flow.W + params.lift * radius, section)
    section = np.where(river, flow.W + lift, section)
    hydro.downstream_max(flow.order, recv, section)
    seg = np.flatnonzero(river)
    donor = _main_donors(river, recv, acc)
    river_mesh = None
    length = 0.0
    heads = 0
    if seg.size:
        positions, normals = hydro.ribbons(
            seg, recv, donor, np.ascontiguousarray(river, np.uint8), unit, section, width
        )
        d = unit[recv[seg]] - unit[seg]
        step = np.sqrt(d[:, 0] * d[:, 0] + d[:, 2] * d[:, 2] + d[:, 1] * d[:, 1])
        length = float(step.sum())
        steps = np.zeros(len(alt))
        steps[seg] = step
        mouth = mouth_distance(river, recv, steps)
        up, down = mouth[seg], mouth[recv[seg]]
        # Corners (a b c) (a c d): a b the upstream cross-section, c d the downstream.
        along = np.stack([up, up, down, up, down, down], axis=1).reshape(-1)
        river_mesh = make_mesh(positions, normals, flow=along)
        heads = int(np.count_nonzero(donor[seg] < 0))
    lake_mesh, lake_area = _lake_mesh(unit, faces, flow.W, lake)
    count = int(lake.max()) + 1 if (lake >= 0).any() else 0
    return Water(
        alt, flow.W, lake, river, recv, acc, river_mesh, lake_mesh, heads, length, count,
        lake_area / (radius * radius),
    )  # fmt: skip
