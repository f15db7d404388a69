"""Broadleaf: recursive branches ending in jittered icosphere-blob canopies."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...geometry.mesh import TriMesh
from ...rng import normal
from .._common import soup, srgb
from ..branching import BranchingParams, build_skeleton
from ._base import Species, TreeSkeleton, blob_part, make_blobs, register, tree_skeleton, wood_part


def _branching() -> BranchingParams:
    return BranchingParams(
        levels=2,
        children=(4, 3),
        angle=(42.0, 38.0),
        length=0.55,
        length_ratio=(0.62, 0.55),
        radius=0.055,
        radius_ratio=(0.55, 0.6),
        taper=0.55,
        sections=(3, 2, 2),
        start=(0.5, 0.3),
        tropism_strength=(0.0, 0.12, 0.1),
        jitter=0.2,
        lean=5.0,
    )


@dataclass(frozen=True)
class BroadleafParams:
    """An oak-like tree: two levels of branches, a blob on every twig tip.

    branching: the branching model (trunk length 0.55 before normalising).
    blob_radius: canopy blob radius, branching units; blob_jitter: its
        relative random variation.
    blobs_per_tip: blobs around each twig tip (1 to 5).
    crown_blob: radius of one extra blob at the trunk top, in blob radii (0: none).
    blob_level: icosphere level of the blobs (0: 20, 1: 80 triangles).
    blob_noise, blob_frequency: radial lumpiness of the blobs and its scale.
    sides: ring vertices per branch level (trunk first).
    bark, leaves: linear RGB.
    """

    branching: BranchingParams = field(default_factory=_branching)
    blob_radius: float = 0.17
    blob_jitter: float = 0.2
    blobs_per_tip: int = 1
    crown_blob: float = 1.5
    blob_level: int = 1
    blob_noise: float = 0.18
    blob_frequency: float = 1.3
    sides: tuple[int, ...] = (6, 4, 3)
    bark: tuple[float, float, float] = srgb("#5b4030")
    leaves: tuple[float, float, float] = srgb("#4f8f3a")

    def __post_init__(self) -> None:
        if not 1 <= self.blobs_per_tip <= 5 or self.blob_level not in (0, 1, 2):
            raise ValueError("blobs_per_tip must lie in 1..5 and blob_level in 0..2")


def canopy(
    wood, rng: np.random.Generator, radius: float, jitter: float, per_tip: int, crown: float
):
    """Blobs at the wood's tips (``per_tip`` each, scattered) plus an optional crown blob."""
    tips = wood.end[wood.tip]
    k = tips.shape[0]
    centers = np.repeat(tips, per_tip, axis=0)
    if per_tip > 1:
        centers = centers + normal(rng, centers.shape, scale=0.6 * radius)
    r = radius * (1.0 + jitter * rng.uniform(-1.0, 1.0, size=k * per_tip))
    if crown > 0:
        trunk_top = wood.end[(wood.level == 0)][-1]
        centers = np.concatenate([centers, trunk_top[None] + [0.0, 0.5 * radius, 0.0]])
        r = np.concatenate([r, [crown * radius]])
    return make_blobs(centers, r, rng)


def skeleton(params: BroadleafParams, rng: np.random.Generator) -> TreeSkeleton:
    p = params
    wood = build_skeleton(p.branching, rng)
    blobs = canopy(wood, rng, p.blob_radius, p.blob_jitter, p.blobs_per_tip, p.crown_blob)
    return tree_skeleton(wood, rng, blobs=blobs)


def mesh(skel: TreeSkeleton, params: BroadleafParams) -> TriMesh:
    p = params
    parts = wood_part(skel, p.sides, p.bark)
    parts.append(blob_part(skel, p.blob_level, p.leaves, p.blob_noise, p.blob_frequency))
    return soup(parts)


register(Species("broadleaf", BroadleafParams, skeleton, mesh, foliage=("leaves",), bark=("bark",)))
