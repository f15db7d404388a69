"""Cactus: a ribbed capsule with 0 to 3 L-shaped arms."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ...geometry.mesh import TriMesh
from .._common import check_range, soup, srgb
from ..branching import BranchingParams, build_skeleton
from ._base import Species, TreeSkeleton, register, tree_skeleton, wood_part


def _branching() -> BranchingParams:
    return BranchingParams(
        levels=1,
        children=(2,),
        angle=(90.0,),
        length=1.0,
        length_ratio=(0.5,),
        radius=0.12,
        radius_ratio=(0.7,),
        taper=0.1,
        sections=(3, 3),
        start=(0.3,),
        stop=(0.7,),
        tropism_strength=(0.0, 2.5),
        jitter=0.03,
        lean=3.0,
    )


@dataclass(frozen=True)
class CactusParams:
    """A saguaro: the branching model with one level of arms.

    branching: arms leave at 90 degrees and a strong upward tropism (2.5 per
        step) turns them up after the first step: the L. Its ``children`` is
        replaced by the drawn arm count.
    arms: inclusive range of the number of arms (0..3 by default).
    sides: ring vertices; ribs: depth of the ribs (every other ring vertex
        pulled in by this fraction); dome: rings rounding each tip (capsule).
    skin: linear RGB.
    """

    branching: BranchingParams = field(default_factory=_branching)
    arms: tuple[int, int] = (0, 3)
    sides: int = 8
    ribs: float = 0.1
    dome: int = 2
    skin: tuple[float, float, float] = srgb("#4f8a42")

    def __post_init__(self) -> None:
        check_range("arms", self.arms, 0, 8)


def skeleton(params: CactusParams, rng: np.random.Generator) -> TreeSkeleton:
    n = int(rng.integers(params.arms[0], params.arms[1] + 1))
    wood = build_skeleton(replace(params.branching, children=(n,)), rng)
    return tree_skeleton(wood, rng)


def mesh(skel: TreeSkeleton, params: CactusParams) -> TriMesh:
    p = params
    return soup(wood_part(skel, (p.sides,), p.skin, tint=0.05, ribs=p.ribs, dome=p.dome))


register(Species("cactus", CactusParams, skeleton, mesh, foliage=("skin",)))
