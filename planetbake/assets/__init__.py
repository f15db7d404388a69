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

# The mesh kinds that are not tree species, and those of them that float (the
# others stand on the ground and keep their base's outline in every LOD).
MESH_KINDS: dict[str, AssetGenerator] = {}
FLOATING: set[str] = set()
GROUND_BASE = 0.02

# Every mesh generator by kind name: a live view of the tree species registry
# and of MESH_KINDS (a kind registered later is an asset kind at once). A
# kind's name is also its random stream name.
ASSET_KINDS: ChainMap[str, AssetGenerator] = ChainMap(SPECIES, MESH_KINDS)  # type: ignore[arg-type]


def register_mesh(name: str, fn: AssetGenerator, *, floating: bool = False) -> None:
    """Make ``fn(params, rng) -> TriMesh`` the mesh kind ``name`` (a new name)."""
    if name in ASSET_KINDS:
        raise ValueError(f"asset kind {name!r} is already registered")
    MESH_KINDS[name] = fn
    if floating:
        FLOATING.add(name)


register_mesh("rock", rock)
register_mesh("cloud", cloud, floating=True)
register_mesh("ring_rock", ring_rock, floating=True)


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
    return lod_chain(mesh, ratios, keep_base=None if kind in FLOATING else GROUND_BASE)


__all__ = [
    "ASSET_KINDS",
    "FLOATING",
    "MESH_KINDS",
    "SPECIES",
    "CloudParams",
    "asset_lods",
    "RingRockParams",
    "RockParams",
    "cloud",
    "ring_rock",
    "rock",
    "register_mesh",
    "variants",
]
