"""Dead tree: bare, gnarly branches, three levels deep."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...geometry.mesh import TriMesh
from .._common import soup, srgb
from ..branching import BranchingParams, build_skeleton
from ._base import Species, TreeSkeleton, register, tree_skeleton, wood_part


def _branching() -> BranchingParams:
    return BranchingParams(
        levels=3,
        children=(4, 3, 2),
        angle=(45.0, 40.0, 35.0),
        length=0.6,
        length_ratio=(0.6, 0.55, 0.5),
        radius=0.05,
        radius_ratio=(0.6, 0.65, 0.7),
        taper=0.6,
        sections=(3, 2, 2, 1),
        start=(0.35, 0.25, 0.2),
        tropism_strength=(0.0, 0.06, 0.0, -0.08),
        jitter=0.35,
        lean=8.0,
    )


@dataclass(frozen=True)
class DeadParams:
    """A snag: the branching model alone, no foliage.

    branching: three gnarly levels (jitter 0.35). sides: ring vertices per
    level. bark: linear RGB (weathered grey-brown).
    """

    branching: BranchingParams = field(default_factory=_branching)
    sides: tuple[int, ...] = (5, 4, 3, 3)
    bark: tuple[float, float, float] = srgb("#6e6258")


def skeleton(params: DeadParams, rng: np.random.Generator) -> TreeSkeleton:
    return tree_skeleton(build_skeleton(params.branching, rng), rng)


def mesh(skel: TreeSkeleton, params: DeadParams) -> TriMesh:
    return soup(wood_part(skel, params.sides, params.bark, tint=0.12))


register(Species("dead", DeadParams, skeleton, mesh, bark=("bark",)))
