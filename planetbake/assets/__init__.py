"""Pure generators for the things on and around a planet, and their placement.

Every generator is ``fn(params, rng) -> TriMesh``: a frozen params dataclass
(None for its documented defaults) and a numpy Generator or an int seed (the
stream ``planetbake.rng.generator(seed, kind, variant)``). The meshes are
flat-shaded triangle soups in local units: float32 positions, unit normals,
linear RGB colours per corner. Ground assets stand on the origin with up
+Y and height about 1; placement scales them.

Modules: ``branching`` (the one tree model), ``trees`` (species registry
``SPECIES``), ``rocks``, ``clouds``, ``lod`` (simplified levels of
detail), ``placement`` (blue noise, surface hits, rules, poses, clouds),
``rings`` (planetary ring instances), ``transforms`` (quaternions, Instances).
"""

from __future__ import annotations

from collections import ChainMap
from collections.abc import Callable, Sequence
from typing import Any

from ..geometry.mesh import TriMesh
from ..rng import generator
from .clouds import CloudParams, cloud
from .lod import DEFAULT_RATIOS, lod_chain
from .rocks import RingRockParams, RockParams, ring_rock, rock
from .trees import SPECIES

AssetGenerator = Callable[..., TriMesh]

# Every mesh generator by kind name: a live view of the tree species registry
# (a species registered later is an asset kind at once) and the other kinds.
# A kind's name is also its random stream name.
ASSET_KINDS: ChainMap[str, AssetGenerator] = ChainMap(
    SPECIES,  # type: ignore[arg-type]
    {"rock": rock, "cloud": cloud, "ring_rock": ring_rock},
)

# Kinds that stand on the ground keep their base's outline in every LOD.
GROUND_BASE = 0.02
_FLOATING = frozenset({"cloud", "ring_rock"})


def variants(kind: str, seed: int, count: int, params: Any = None) -> tuple[TriMesh, ...]:
    """``count`` variants of one kind: variant i from ``generator(seed, kind, i)``.

    Adding variants never changes the earlier ones.
    """
    fn = ASSET_KINDS[kind]
    return tuple(fn(params, generator(seed, kind, i)) for i in range(count))


def asset_lods(
    kind: str,
    seed: int,
    variant: int = 0,
    params: Any = None,
    ratios: Sequence[float] = DEFAULT_RATIOS,
) -> tuple[TriMesh, ...]:
    """The LOD chain (LOD0 first) of variant ``variant`` of ``kind``.

    Every level is the full mesh simplified (``lod.lod_chain``); ground kinds
    hold their base's outline, trees keep at least 48 faces (``Species.lods``).
    """
    if kind in SPECIES:
        return SPECIES[kind].lods(params, seed, variant, ratios)
    mesh = ASSET_KINDS[kind](params, generator(seed, kind, variant))
    return lod_chain(mesh, ratios, keep_base=None if kind in _FLOATING else GROUND_BASE)


__all__ = [
    "ASSET_KINDS",
    "SPECIES",
    "CloudParams",
    "asset_lods",
    "RingRockParams",
    "RockParams",
    "cloud",
    "ring_rock",
    "rock",
    "variants",
]
