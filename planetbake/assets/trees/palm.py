"""Palm: a curved, segmented trunk with drooping fronds at the golden angle."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ... import fmath
from ...geometry.mesh import TriMesh
from .._common import part, soup, srgb
from ..branching import UP, BranchingParams, Skeleton, build_skeleton, mesh_tubes
from ._base import (
    Species,
    TreeSkeleton,
    blob_part,
    make_blobs,
    noise_tint,
    register,
    tree_skeleton,
    wood_part,
)


def _branching() -> BranchingParams:
    return BranchingParams(
        levels=1,
        children=(8,),
        angle=(78.0,),
        length=1.0,
        length_ratio=(0.5,),
        radius=0.04,
        radius_ratio=(1.0,),
        taper=0.35,
        sections=(6, 4),
        start=(0.985,),
        tropism_strength=(0.07, -0.3),
        jitter=0.06,
        lean=22.0,
    )


@dataclass(frozen=True)
class PalmParams:
    """A palm: the trunk leans and bends back up; fronds droop from its top.

    branching: the branching model; level 1 are the fronds (their spiral is
        the golden angle, their negative tropism the droop).
    frond_width: half-width of a frond at its widest, branching units.
    frond_thickness: cross-section height / width of a frond.
    joint: each trunk segment narrows to this fraction of its base radius
        (the segmented look; 1 = smooth).
    coconuts: small blobs under the fronds (0 to 6); coconut_radius.
    trunk_sides, frond_sides: ring vertices.
    bark, fronds, nuts: linear RGB.
    """

    branching: BranchingParams = field(default_factory=_branching)
    frond_width: float = 0.085
    frond_thickness: float = 0.15
    joint: float = 0.8
    coconuts: int = 3
    coconut_radius: float = 0.03
    trunk_sides: int = 6
    frond_sides: int = 4
    bark: tuple[float, float, float] = srgb("#8a6a48")
    fronds: tuple[float, float, float] = srgb("#3f8a3a")
    nuts: tuple[float, float, float] = srgb("#5a3a20")


def _select(s: Skeleton, mask: np.ndarray) -> Skeleton:
    return Skeleton(**{k: getattr(s, k)[mask] for k in Skeleton.__dataclass_fields__})


def skeleton(params: PalmParams, rng: np.random.Generator) -> TreeSkeleton:
    p = params
    grown = build_skeleton(p.branching, rng)
    trunk = _select(grown, grown.level == 0)
    trunk = replace(trunk, radius1=trunk.radius0 * p.joint)
    fronds = _select(grown, grown.level == 1)
    s = max(int(fronds.section.max()) + 1, 1) if fronds.segment_count else 1
    t0 = fronds.section / s
    t1 = (fronds.section + 1) / s
    fronds = replace(
        fronds,
        radius0=p.frond_width * fmath.sin(math.pi * (0.1 + 0.9 * t0)),
        radius1=np.where(t1 >= 1.0, 0.0, p.frond_width * fmath.sin(math.pi * (0.1 + 0.9 * t1))),
    )
    top = trunk.end[-1]
    az = rng.uniform(0.0, 2.0 * math.pi) + 2.0 * math.pi * np.arange(p.coconuts) / max(
        p.coconuts, 1
    )
    ring = 1.3 * p.coconut_radius
    s_az, c_az = fmath.sincos(az)
    centers = top[None] + np.stack(
        [ring * c_az, np.full(p.coconuts, -1.2 * p.coconut_radius), ring * s_az], 1
    )
    nuts = make_blobs(centers, np.full(p.coconuts, p.coconut_radius), rng, squash=(0.9, 1.0))
    return tree_skeleton(trunk, rng, foliage=fronds, blobs=nuts)


def mesh(skel: TreeSkeleton, params: PalmParams) -> TriMesh:
    p = params
    parts = wood_part(skel, (p.trunk_sides,), p.bark, split=True)
    v, f, _ = mesh_tubes(skel.foliage, p.frond_sides, aspect=p.frond_thickness, lateral=UP)
    shade = noise_tint(v, f, skel.perm, 0.1, 5.0)
    parts.append(part(v, f, np.asarray(p.fronds)[None] * shade[:, None]))
    if skel.blobs.count:
        parts.append(blob_part(skel, 0, p.nuts, amplitude=0.05))
    return soup(parts)


register(Species("palm", PalmParams, skeleton, mesh, foliage=("fronds",), bark=("bark",)))
