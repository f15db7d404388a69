"""Decorations of a planet: every registered layer kind, as instanced prototypes.

Generic over ``planetbake.layers.LAYERS``: each kind's active sections place
their instances (``LayerKind.place``), and this module turns them into Scene
containers, one Instancer per kind (named by its preset key, its Role from the
kind's family) with prototype MeshNodes and their LOD chains. Every section
draws from its own named streams, so changing one layer never moves another.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .layers import LAYERS, Ground, LayerKind, Placed
from .scene import Instancer, MeshNode, Role, make_instancer


def prototypes(
    preset: Any, kind: str, variants: int, material: str, suffix: str = ""
) -> tuple[MeshNode, ...]:
    """``variants`` prototype MeshNodes ``<kind>_<v><suffix>``, each with its LOD chain."""
    from .assets import asset_lods  # the generators load only for a bake that decorates

    out = []
    for v in range(variants):
        chain = asset_lods(kind, preset.seed, v, ratios=preset.output.asset_lods)
        out.append(
            MeshNode(
                f"{kind}_{v}{suffix}",
                chain[0],
                material,
                lods=tuple(chain[1:]),
                levels=tuple(range(len(chain))),
            )
        )
    return tuple(out)


def decorates(preset: Any) -> bool:
    """Whether any layer kind has an active section in ``preset``."""
    return any(k.sections(preset) for k in LAYERS.values())


def needs_surface(preset: Any) -> bool:
    """Whether an active ground layer needs the planet surface's triangles."""
    return any(k.family == "ground" and k.sections(preset) for k in LAYERS.values())


def _instancer(preset: Any, kind: LayerKind, placed: list[Placed]) -> Instancer | None:
    """One Instancer of ``kind`` from its sections' placements, or None if empty.

    Sections that mesh the same (asset, material, variants) share prototypes;
    a second set of one asset kind is named ``<asset>_<v>_<material>_<variants>``.
    """
    if not placed or sum(p.instances.count for p in placed) == 0:
        return None
    protos: list[MeshNode] = []
    first: dict[tuple[str, str, int], int] = {}
    offsets = []
    for p in placed:
        key = (p.asset, p.material, p.variants)
        if key not in first:
            same_asset = any(k[0] == p.asset for k in first)
            suffix = f"_{p.material}_{p.variants}" if same_asset else ""
            first[key] = len(protos)
            protos.extend(prototypes(preset, p.asset, p.variants, p.material, suffix))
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


def decorate(
    preset: Any, surface: np.ndarray, terrain_top: float, level: int | None = None
) -> tuple[Instancer, ...]:
    """Every decoration layer of ``preset`` as Instancers, in registry order.

    surface: (F, 3, 3) triangles of the most detailed exported planet LOD, so
    that ground instances stand on what engines will draw (may be empty when
    ``needs_surface`` is false); terrain_top: the highest altitude of that
    surface (clouds float above it); level: the icosphere level of that LOD
    (faces in icosphere order), which lets placement locate faces by descent
    instead of searching.
    """
    ground = Ground(surface, level, terrain_top)
    out: list[Instancer] = []
    for kind in LAYERS.values():
        placed = [kind.place(preset, s, i, ground) for i, s in kind.sections(preset)]
        if (inst := _instancer(preset, kind, placed)) is not None:
            out.append(inst)
    return tuple(out)
