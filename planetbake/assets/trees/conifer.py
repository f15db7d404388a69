"""Conifer: stacked cones on a thin trunk (the low-poly pine)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...geometry.mesh import TriMesh, normalize
from ...geometry.vectors import dot
from ...rng import normal
from .._common import check_range, part, soup, srgb
from ..branching import BranchingParams, build_skeleton, mesh_tubes, polyline_skeleton
from ._base import Species, TreeSkeleton, noise_tint, register, tree_skeleton, wood_part


def _trunk() -> BranchingParams:
    return BranchingParams(
        levels=0,
        length=1.0,
        radius=0.045,
        taper=0.5,
        sections=(2,),
        tropism_strength=(0.0,),
        jitter=0.05,
        lean=4.0,
    )


@dataclass(frozen=True)
class ConiferParams:
    """A pine: a thin straight trunk through 3 to 5 stacked cones.

    trunk: the branching model with levels=0 (trunk only), length 1.
    tiers: inclusive range of the number of cones.
    crown: (base, apex) of the crown as fractions of the trunk length: the
        lowest cone's base and the top cone's apex.
    tier_radius: (bottom, top) cone base radius, trunk-length units.
    jitter: relative random variation of cone radius, height and tilt.
    sides: cone ring vertices; trunk_sides: trunk ring vertices.
    bark, needles: linear RGB.
    """

    trunk: BranchingParams = field(default_factory=_trunk)
    tiers: tuple[int, int] = (3, 5)
    crown: tuple[float, float] = (0.2, 1.15)
    tier_radius: tuple[float, float] = (0.36, 0.14)
    jitter: float = 0.1
    sides: int = 7
    trunk_sides: int = 5
    bark: tuple[float, float, float] = srgb("#5a3d28")
    needles: tuple[float, float, float] = srgb("#2f6b3a")

    def __post_init__(self) -> None:
        check_range("tiers", self.tiers, 1, 12)
        check_range("crown", self.crown, 0.0, 3.0)


def skeleton(params: ConiferParams, rng: np.random.Generator) -> TreeSkeleton:
    """Trunk from the branching model, then one cone segment per tier."""
    p = params
    wood = build_skeleton(p.trunk, rng)
    n = int(rng.integers(p.tiers[0], p.tiers[1] + 1))
    lo, hi = p.crown[0] * p.trunk.length, p.crown[1] * p.trunk.length
    step = (hi - lo) / (n + 1)
    i = np.arange(n)
    base_y = lo + i * step + p.jitter * step * rng.uniform(-0.3, 0.3, size=n)
    height = 2.0 * step * (1.0 + p.jitter * rng.uniform(-0.5, 0.5, size=n))
    frac = i / max(n - 1, 1)
    radius = p.tier_radius[0] + (p.tier_radius[1] - p.tier_radius[0]) * frac
    radius = radius * (1.0 + p.jitter * rng.uniform(-1.0, 1.0, size=n))
    tilt = p.jitter * 0.5 * normal(rng, (n, 3))
    twist = rng.uniform(0.0, 2.0 * np.pi, size=n)

    # Cone bases on the line from the trunk's base to its top (extended past it).
    axis = normalize((wood.end[-1] - wood.start[0])[None])[0]
    base = axis[None] * (base_y / max(axis[1], 1e-6))[:, None]
    direction = normalize(axis[None] + tilt - dot(tilt, axis)[:, None] * axis)
    pts = np.stack([base, base + direction * height[:, None]], axis=1)
    radii = np.stack([radius, np.zeros(n)], axis=1)
    cones = polyline_skeleton(pts, radii, level=1)
    return tree_skeleton(wood, rng, foliage=cones, twist=twist)


def mesh(skel: TreeSkeleton, params: ConiferParams) -> TriMesh:
    """Trunk tube and one capped cone per tier; needles shaded per cone and face."""
    p = params
    parts = wood_part(skel, (p.trunk_sides,), p.bark)
    v, f, owner = mesh_tubes(skel.foliage, p.sides, twist=skel.twist)
    tier_shade = 1.0 - 0.12 * (skel.foliage.branch[owner] % 2)
    shade = tier_shade * noise_tint(v, f, skel.perm, 0.06, 6.0)
    parts.append(part(v, f, np.asarray(p.needles)[None] * shade[:, None]))
    return soup(parts)


register(Species("conifer", ConiferParams, skeleton, mesh, foliage=("needles",), bark=("bark",)))
