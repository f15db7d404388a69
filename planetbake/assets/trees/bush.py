"""Bush: a very short trunk, several stems, a blob on each."""

from __future__ import annotations

from dataclasses import dataclass, field

from .._common import srgb
from ..branching import BranchingParams
from . import broadleaf
from ._base import Species, register


def _branching() -> BranchingParams:
    return BranchingParams(
        levels=1,
        children=(6,),
        angle=(50.0,),
        length=0.1,
        length_ratio=(2.6,),
        radius=0.035,
        radius_ratio=(0.75,),
        taper=0.3,
        sections=(1, 2),
        start=(0.4,),
        tropism_strength=(0.0, 0.3),
        jitter=0.25,
        lean=6.0,
    )


@dataclass(frozen=True)
class BushParams:
    """A shrub: stems fanning out of a stub, each ending in a blob.

    branching: the branching model (trunk 0.1 long, 6 stems 2.6 times longer).
    blob_radius, blob_jitter, blobs_per_tip, crown_blob, blob_level,
    blob_noise, blob_frequency: as for the broadleaf (branching units).
    sides: ring vertices per level. bark, leaves: linear RGB.
    """

    branching: BranchingParams = field(default_factory=_branching)
    blob_radius: float = 0.13
    blob_jitter: float = 0.25
    blobs_per_tip: int = 1
    crown_blob: float = 1.3
    blob_level: int = 0
    blob_noise: float = 0.15
    blob_frequency: float = 1.1
    sides: tuple[int, ...] = (5, 3)
    bark: tuple[float, float, float] = srgb("#4a3626")
    leaves: tuple[float, float, float] = srgb("#5a8f34")


# A bush is a broadleaf in miniature: the same skeleton (wood plus canopy blobs)
# and the same meshing, with its own parameters.
skeleton = broadleaf.skeleton
mesh = broadleaf.mesh


register(Species("bush", BushParams, skeleton, mesh, foliage=("leaves",), bark=("bark",)))
