"""Decorations of a planet: every active layer section, as instanced prototypes.

Generic over ``planetbake.layers.LAYERS``: the bake's active sections
(``layers.active_sections``, asked once per bake) place their instances
(``LayerKind.place`` with the bake's ``World``), and this module turns them
into Scene containers, one Instancer per kind (named by its preset key, its
Role from the kind's family) with prototype MeshNodes and their LOD chains.
Every section draws from its own named streams, so changing one layer never
moves another. Nothing here reads the preset.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from .layers import LAYERS, LayerKind, Placed, Section, World
from .scene import Instancer, MeshNode, Role, make_instancer

# A prototype's level is drawn while its triangles cover, on average, at least this
# many pixels of a 1920 x 1080 viewport (asset_coverage).
TRIANGLE_PIXELS = 16.0
VIEWPORT_PIXELS = 1920.0 * 1080.0


def asset_coverage(faces: tuple[int, ...]) -> tuple[float, ...]:
    """MSFT_screencoverage of a prototype's LOD chain, LOD0 first: (n,) floats.

    faces: each level's face count, LOD0 first. Level i is drawn while the
    instance's bounding sphere covers at least ``faces[i] * TRIANGLE_PIXELS /
    VIEWPORT_PIXELS`` of the viewport's area (its triangles about 16 px each on a
    1080p screen; below it the next level's are big enough), to 6 significant
    digits, each at most half the finer
    level's (so they strictly decrease, as check wants, also where simplification
    could not remove faces); the last is 0 (the coarsest at any distance). A tree of
    300 faces keeps LOD0 while it covers 0.23 % of the screen, 70 px square.
    """
    out: list[float] = []
    for f in faces[:-1]:
        c = min(1.0, f * TRIANGLE_PIXELS / VIEWPORT_PIXELS)
        if out:
            c = min(c, out[-1] * 0.5)
        out.append(float(f"{c:.6g}"))
    return (*out, 0.0) if faces else ()


def prototypes(
    world: World, kind: str, variants: int, material: str, suffix: str = "", params: Any = None
) -> tuple[MeshNode, ...]:
    """``variants`` prototype MeshNodes ``<kind>_<v><suffix>``, each with its LOD chain
    (of the generator's ``params``, None: its defaults) and the chain's screen
    coverages (``asset_coverage``)."""
    from .assets import asset_lods  # the generators load only for a bake that decorates

    out = []
    for v in range(variants):
        chain = asset_lods(kind, world.seed, v, params=params, ratios=world.asset_lods)
        out.append(
            MeshNode(
                f"{kind}_{v}{suffix}",
                chain[0],
                material,
                lods=tuple(chain[1:]),
                coverage=asset_coverage(tuple(m.face_count for m in chain))
                if len(chain) > 1
                else (),
                levels=tuple(range(len(chain))),
            )
        )
    return tuple(out)


def needs_surface(sections: tuple[Section, ...]) -> bool:
    """Whether an active ground layer needs the planet surface's triangles."""
    return any(s.kind.family == "ground" for s in sections)


def _instancer(world: World, kind: LayerKind, placed: list[Placed]) -> Instancer | None:
    """One Instancer of ``kind`` from its sections' placements, or None if empty.

    Sections that mesh the same (asset, material, variants, params) share
    prototypes; a second set of one asset kind is named
    ``<asset>_<v>_<material>_<variants>``, and ``_<k>`` follows (k the set's
    number among the kind's) where that name is taken (the same material and
    variants, other colours).
    """
    if not placed:
        return None
    protos: list[MeshNode] = []
    first: dict[tuple[str, str, int, Any, str], int] = {}
    suffixes: set[tuple[str, str]] = set()
    offsets = []
    for p in placed:
        key = (p.asset, p.material, p.variants, p.params, p.tag)
        if key not in first:
            same_asset = sum(k[0] == p.asset for k in first)
            suffix = f"_{p.tag}" if p.tag else f"_{p.material}_{p.variants}" if same_asset else ""
            if (p.asset, suffix) in suffixes:
                suffix += f"_{same_asset}"
            suffixes.add((p.asset, suffix))
            first[key] = len(protos)
            protos.extend(prototypes(world, p.asset, p.variants, p.material, suffix, p.params))
        offsets.append(first[key])
    return make_instancer(
        kind.key,
        tuple(protos),
        np.concatenate([p.instances.prototypes + o for p, o in zip(placed, offsets, strict=True)]),
        np.concatenate([p.instances.positions * p.scale for p in placed]),
        np.concatenate([p.instances.rotations for p in placed]),
        np.concatenate([p.instances.scales * p.scale for p in placed]),
        Role(kind.family),
    )


def label(section: Section) -> str:
    """The preset key path of a section: ``vegetation[2]``, ``rocks``."""
    return f"{section.kind.key}[{section.index}]" if section.kind.many else section.kind.key


def decorate(
    sections: tuple[Section, ...], world: World, warn: Callable[[str], None] | None = None
) -> tuple[Instancer, ...]:
    """Every active section as Instancers, one per kind, in registry order.

    A section that places no instance meshes no prototypes (nothing of it is
    written) and is reported once to ``warn`` (one line naming its key path).

    world.surface: (F, 3, 3) triangles of the most detailed exported planet
    LOD, so that ground instances stand on what engines will draw (may be
    empty when ``needs_surface`` is false); world.terrain_top: the highest
    altitude of that surface (clouds float above it); world.level: the
    icosphere level of that LOD (faces in icosphere order), which lets
    placement locate faces by descent instead of searching. Ground sections are
    placed in registry order (vegetation's list in order, then rocks), each handed
    the positions of every ground instance before it (``World.taken``), which it
    keeps its ``clearance`` from: a rock never stands through a tree.
    """
    out: list[Instancer] = []
    taken: list[np.ndarray] = []  # ground instances so far, scene units
    for kind in LAYERS.values():
        placed = []
        for s in sections:
            if s.kind is not kind:
                continue
            ground = s.kind.family == "ground"
            here = replace(world, taken=np.concatenate(taken)) if ground and taken else world
            got = s.kind.place(s.section, s.index, here)
            sets = [p for p in (got if isinstance(got, tuple) else (got,)) if p.instances.count]
            placed.extend(sets)
            if ground:
                taken.extend(np.asarray(p.instances.positions, np.float64) * p.scale for p in sets)
            if not sets and warn is not None:
                asset = (
                    got[0].asset if isinstance(got, tuple) and got else getattr(got, "asset", "")
                )
                warn(f"{label(s)} ({asset}) placed no instances; no prototypes written for it")
        if (inst := _instancer(world, kind, placed)) is not None:
            out.append(inst)
    return tuple(out)
