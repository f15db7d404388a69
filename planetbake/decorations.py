"""Decorations of a planet: trees, rocks, clouds and a ring, as instanced prototypes.

Turns the preset's layers into the assets package's generators and placement
functions, and their results into Scene containers (prototype MeshNodes with
LOD chains, Instancers). Every layer draws from its own named streams, so
changing one layer never moves another.
"""

from __future__ import annotations

import numpy as np

from .assets import asset_lods
from .assets.placement import (
    CloudLayerParams,
    InstanceRules,
    PlacementRules,
    moisture_field,
    place_clouds,
    scatter,
)
from .assets.rings import RingParams, ring_instances
from .assets.transforms import Instances
from .preset.model import Preset, RockLayer, TreeLayer
from .rng import generator
from .scene import Instancer, MeshNode, Role, make_instancer
from .terrain.height import heights, sea_altitude


def prototypes(
    preset: Preset, kind: str, variants: int, material: str, suffix: str = ""
) -> tuple[MeshNode, ...]:
    """``variants`` prototype MeshNodes ``<kind>_<v><suffix>``, each with its LOD chain."""
    out = []
    for v in range(variants):
        chain = asset_lods(kind, preset.seed, v, ratios=preset.output.asset_lods)
        out.append(MeshNode(f"{kind}_{v}{suffix}", chain[0], material, lods=tuple(chain[1:]),
                            levels=tuple(range(len(chain)))))  # fmt: skip
    return tuple(out)


def _ground(
    preset: Preset,
    surface: np.ndarray,
    layer: TreeLayer | RockLayer,
    name: str,
    count: int,
    align: str,
    level: int | None,
) -> Instances:
    """Instances of one ground layer on the exported surface ``surface`` (F, 3, 3)
    (icosphere ``level``, see ``placement.surface_point``)."""
    radius = preset.planet.radius
    rules = PlacementRules(height=layer.height, max_slope=layer.max_slope,
                           latitude=layer.latitude, moisture=layer.moisture,
                           density=layer.density, count=layer.count)  # fmt: skip
    pose = InstanceRules(align=align, size=layer.size * radius)  # type: ignore[arg-type]
    sea = sea_altitude(radius, preset.terrain) if preset.ocean.enabled else None
    return scatter(
        surface,
        lambda dirs: heights(dirs, preset.terrain, preset.seed),
        rules,
        pose,
        preset.seed,
        name,
        spacing=layer.spacing,
        prototypes=count,
        sea_level=preset.terrain.sea_level,
        sea_radius=sea,
        moisture_fn=lambda dirs: moisture_field(dirs, preset.seed),
        level=level,
    )


def _instancer(name: str, protos: tuple[MeshNode, ...], parts: list[Instances],
               offsets: list[int], scale: float = 1.0,
               role: Role = Role.GROUND) -> Instancer | None:  # fmt: skip
    """One Instancer from several layers' Instances (prototype indices offset)."""
    if not parts or sum(p.count for p in parts) == 0:
        return None
    return make_instancer(
        name,
        protos,
        np.concatenate([p.prototypes + o for p, o in zip(parts, offsets, strict=True)]),
        np.concatenate([p.positions for p in parts]) * scale,
        np.concatenate([p.rotations for p in parts]),
        np.concatenate([p.scales for p in parts]) * scale,
        role,
    )


def decorate(
    preset: Preset, surface: np.ndarray, terrain_top: float, level: int | None = None
) -> tuple[Instancer, ...]:
    """Every decoration layer of ``preset`` as Instancers.

    surface: (F, 3, 3) triangles of the most detailed exported planet LOD, so
    that ground instances stand on what engines will draw; terrain_top: the
    highest altitude of that surface (clouds float above it); level: the
    icosphere level of that LOD (faces in icosphere order), which lets
    placement locate faces by descent instead of searching.
    """
    out: list[Instancer] = []
    # Trees: one instancer, prototypes of every layer, each layer its own streams.
    protos: list[MeshNode] = []
    parts, offsets = [], []
    first: dict[tuple[str, str, int], int] = {}  # layers of one kind share their meshes
    for i, layer in enumerate(preset.vegetation):
        key = (layer.kind, layer.material, layer.variants)
        if key not in first:
            same_kind = any(k[0] == layer.kind for k in first)
            suffix = f"_{layer.material}_{layer.variants}" if same_kind else ""
            first[key] = len(protos)
            protos.extend(prototypes(preset, layer.kind, layer.variants, layer.material, suffix))
        parts.append(_ground(preset, surface, layer, f"vegetation/{i}/{layer.kind}",
                             layer.variants, "radial", level))  # fmt: skip
        offsets.append(first[key])
    if (trees := _instancer("vegetation", tuple(protos), parts, offsets)) is not None:
        out.append(trees)

    if preset.rocks.enabled:
        rocks = prototypes(preset, "rock", preset.rocks.variants, preset.rocks.material)
        placed = _ground(preset, surface, preset.rocks, "rocks", len(rocks), "normal", level)
        if (inst := _instancer("rocks", rocks, [placed], [0])) is not None:
            out.append(inst)

    if preset.clouds.enabled:
        c = preset.clouds
        clouds = prototypes(preset, "cloud", c.variants, c.material)
        r = preset.planet.radius
        params = CloudLayerParams(spacing=c.spacing, coverage=c.coverage, radius=c.radius * r,
                                  size=c.size * r, clearance=0.04 * r,
                                  altitude_jitter=0.03 * r)  # fmt: skip
        placed = place_clouds(params, preset.seed, len(clouds), terrain_top)
        if (inst := _instancer("clouds", clouds, [placed], [0], role=Role.AIRBORNE)) is not None:
            out.append(inst)

    if preset.ring.enabled:
        g = preset.ring
        rocks = prototypes(preset, "ring_rock", g.variants, g.material)
        params = RingParams(edges=g.edges, density=g.density, count=g.count,
                            thickness=g.thickness, tilt=g.tilt, size_range=g.size_range,
                            size_exponent=g.size_exponent)  # fmt: skip
        placed = ring_instances(params, generator(preset.seed, "rings", 0), len(rocks))
        if (
            inst := _instancer("ring", rocks, [placed], [0], preset.planet.radius, Role.RING)
        ) is not None:
            out.append(inst)
    return tuple(out)
