"""The bake pipeline: a list of named stages from a Preset to a Scene.

Each stage is a pure function of the preset and the state the earlier stages
left; the runner times every stage and reports it to an optional callback
(the CLI's progress display). Generators never write files.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from . import __version__
from .decorations import decorate, needs_surface
from .geometry.icosphere import Icosphere, icosphere_levels
from .geometry.mesh import (
    TriMesh,
    face_normals,
    flat_mesh,
    make_mesh,
    vertex_normals,
    with_biome,
)
from .geometry.uv import with_uvs
from .layers import World, active_sections
from .materials import Material, Texture
from .preset.materials import resolve_materials
from .preset.model import Preset
from .resources import check_memory
from .scene import (
    Biomes,
    Collider,
    Instancer,
    MapMesh,
    MeshNode,
    Role,
    Scene,
    SurfaceMaps,
    Tiles,
    WaterSummary,
)
from .terrain.climate import Climate
from .terrain.erosion import Surface
from .terrain.height import TerrainParams, altitude_range, altitudes, heights, sea_altitude
from .terrain.palette import color_by_altitude

StageCallback = Callable[[str, float], None]


@dataclass
class BakeState:
    """What the stages hand on to each other (internal to one bake)."""

    spheres: dict[int, Icosphere] = field(default_factory=dict)
    terrain: TerrainParams | None = None  # the preset's terrain, converted once
    height: np.ndarray | None = None  # (V_max,) float64 height units, finest level's vertices
    altitude: np.ndarray | None = None  # (V_max,) float64, finest level's vertices
    function_altitude: np.ndarray | None = None  # the height function's, before erosion
    surface: Surface | None = None  # the finest level's graph (erosion, climate, rivers)
    climate: Climate | None = None  # the preset's climate at the finest level's vertices
    biomes: Biomes | None = None  # each LOD's face biomes (with a climate)
    water: list[MeshNode] = field(default_factory=list)  # the rivers' and lakes' nodes
    water_summary: WaterSummary | None = None
    planet_lods: list[TriMesh] = field(default_factory=list)
    ocean: TriMesh | None = None
    materials: dict[str, Material] = field(default_factory=dict)
    instancers: list[Instancer] = field(default_factory=list)
    standalone: list[MeshNode] = field(default_factory=list)
    colliders: list[Collider] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)  # Scene.warnings
    tiles: Tiles | None = None  # output.tiles
    scene: Scene | None = None


def _stage_icospheres(preset: Preset, st: BakeState) -> None:
    levels = list(preset.planet.lods)
    if preset.ocean.enabled:
        levels.append(preset.ocean.level)
    st.spheres = icosphere_levels(levels)


def _stage_terrain(preset: Preset, st: BakeState) -> None:
    # Coarser levels' vertices are a prefix of the finest level's, so one
    # evaluation at the finest level serves every LOD, bit for bit.
    finest = st.spheres[preset.planet.lods[0]]
    st.terrain = preset.terrain.params(preset.textures)
    st.height = heights(finest.vertices, st.terrain, preset.seed)
    st.altitude = altitudes(st.height, preset.planet.radius, st.terrain)
    st.function_altitude = st.altitude


def finest_surface(preset: Preset, st: BakeState) -> Surface:
    """The finest level's graph (``terrain.erosion.surface``), built once per bake for
    the erosion, climate and rivers stages."""
    if st.surface is None:
        from .terrain.erosion import surface

        finest = st.spheres[preset.planet.lods[0]]
        st.surface = surface(finest.vertices, finest.faces)
    return st.surface


def _stage_erosion(preset: Preset, st: BakeState) -> None:
    # The finest level's heights eroded once, before anything reads them: every LOD
    # takes a prefix of the same altitudes, so the LODs stay exactly nested. In height
    # units (the sea at sea_level; a height unit is max_deformation planet radii, so
    # slopes are measured on the exported, exaggerated relief).
    section = preset.section("erosion")
    if section is None or preset.terrain.max_deformation == 0:
        return
    from .terrain.erosion import erode

    assert st.terrain is not None and st.height is not None
    st.height = erode(
        finest_surface(preset, st),
        st.height,
        st.terrain.sea_level,
        1.0 / st.terrain.max_deformation,
        section.params(),
    )
    st.altitude = altitudes(st.height, preset.planet.radius, st.terrain)


def _stage_climate(preset: Preset, st: BakeState) -> None:
    # Temperature and moisture at the finest level's vertices, once: every coarser
    # LOD reads a prefix, as it does the altitudes. Moisture comes from the ocean
    # the bake exports (none without one: the noise alone).
    section = preset.section("climate")
    if section is None:
        return
    from .terrain.climate import climate

    assert st.terrain is not None and st.height is not None and st.altitude is not None
    finest = st.spheres[preset.planet.lods[0]]
    n = len(finest.vertices)
    if preset.ocean.enabled:
        ocean = st.altitude <= sea_altitude(preset.planet.radius, st.terrain)
    else:
        ocean = np.zeros(n, bool)
    st.climate = climate(
        finest.vertices,
        st.height,
        st.terrain.sea_level,
        ocean,
        finest_surface(preset, st).graph,
        section.params(preset.palette.blend),
        preset.seed,
    )


def palette_span(preset: Preset) -> tuple[float, float]:
    """Altitudes at the bottom and top of the colour table (palette.range)."""
    lo, hi = preset.palette.range
    r, d = preset.planet.radius, preset.terrain.max_deformation
    return r * (1.0 + lo * d), r * (1.0 + hi * d)


def planet_mesh(sphere: Icosphere, altitude: np.ndarray, preset: Preset) -> TriMesh:
    """The displaced, coloured, shaded planet mesh of one LOD.

    altitude: (V,) float64 distances from the centre for ``sphere``'s vertices.
    """
    positions = sphere.vertices * altitude[:, None]
    low, high = palette_span(preset)
    faces = sphere.faces
    palette = preset.palette.params()
    if preset.planet.shading == "smooth":
        colors = color_by_altitude(altitude, low, high, palette)
        return make_mesh(positions, vertex_normals(positions, faces), colors, faces)
    if preset.palette.per_face:
        face_alt = altitude[faces].mean(axis=1)
        return flat_mesh(
            positions, faces, face_colors=color_by_altitude(face_alt, low, high, palette)
        )
    return flat_mesh(positions, faces, color_by_altitude(altitude, low, high, palette))


def _stage_rivers(preset: Preset, st: BakeState) -> None:
    # Lakes and rivers on the finest level's graph, after erosion and the climate (whose
    # moisture weighs each vertex's rain). Filling small depressions and carving beds
    # change the finest level's altitudes only: every LOD is still a prefix of them.
    section = preset.section("rivers")
    if section is None:
        return
    from .terrain.water import rivers

    assert st.terrain is not None and st.altitude is not None
    radius = preset.planet.radius
    sea = sea_altitude(radius, st.terrain)
    rain = None if st.climate is None else st.climate.moisture
    water = rivers(finest_surface(preset, st), st.altitude, sea, radius, section.params(), rain)
    st.altitude = water.altitude
    for name, mesh, material, role in (
        ("rivers", water.rivers, section.material, Role.RIVER),
        ("lakes", water.lakes, section.lake_material, Role.LAKE),
    ):
        if mesh is not None:
            st.water.append(MeshNode(name, mesh, material, role=role))
    st.water_summary = WaterSummary(water.heads, water.length, water.lake_count, water.lake_area)


def climate_mesh(
    sphere: Icosphere, altitude: np.ndarray, preset: Preset, state: Climate, sea: float
) -> tuple[TriMesh, np.ndarray]:
    """The planet mesh of one LOD coloured by its biomes, and its faces' biomes (F,) uint8.

    altitude: (V,) float64 distances from the centre for ``sphere``'s vertices; state:
    the climate at (a prefix of) them; sea: the sea's altitude. A face's biome is its
    corners' mean climate's, rock where the face is steep, ocean where its mean
    altitude is under the sea (with an ocean). Colours follow ``palette.per_face`` as
    without a climate: a vertex's own biome (rock by its vertex normal) or its face's;
    the seabed keeps the palette's colours. Each mesh vertex carries the biome of its
    face (flat shading) or its own (smooth): ``TriMesh.biome``.
    """
    from .terrain import climate as cl

    params = state.params
    n = sphere.vertices.shape[0]
    temperature, moisture = state.temperature[:n], state.moisture[:n]
    positions = sphere.vertices * altitude[:, None]
    faces = sphere.faces
    low, high = palette_span(preset)
    palette = preset.palette.params()
    ocean_alt = sea if preset.ocean.enabled else None
    wet = len(params.biomes) + 1  # the ocean's index

    def face_mean(v: np.ndarray) -> np.ndarray:
        return ((v[faces[:, 0]] + v[faces[:, 1]]) + v[faces[:, 2]]) / 3.0

    def colors(t: np.ndarray, m: np.ndarray, alt: np.ndarray, biome: np.ndarray) -> np.ndarray:
        rgb = cl.land_colors(t, m, alt, biome, sea, high, params, palette.blend)
        under = np.flatnonzero(biome == wet)
        if under.size:
            rgb[under] = color_by_altitude(alt[under], low, high, palette)
        return rgb

    face_alt = altitude[faces].mean(axis=1)
    face_t, face_m = face_mean(temperature), face_mean(moisture)
    centre = np.stack([face_mean(positions[:, k]) for k in range(3)], axis=1)
    face_cos = cl.slope_cosines(centre, face_normals(positions, faces))
    face_biome = cl.biome_indices(face_t, face_m, face_alt, face_cos, ocean_alt, params)
    if preset.planet.shading == "flat" and preset.palette.per_face:
        mesh = flat_mesh(positions, faces, face_colors=colors(face_t, face_m, face_alt, face_biome))
        return with_biome(mesh, np.repeat(face_biome, 3)), face_biome
    normals = vertex_normals(positions, faces)
    cosines = cl.slope_cosines(positions, normals)
    vertex_biome = cl.biome_indices(temperature, moisture, altitude, cosines, ocean_alt, params)
    rgb = colors(temperature, moisture, altitude, vertex_biome)
    if preset.planet.shading == "smooth":
        return make_mesh(positions, normals, rgb, faces, biome=vertex_biome), face_biome
    return with_biome(flat_mesh(positions, faces, rgb), np.repeat(face_biome, 3)), face_biome


def _stage_shade(preset: Preset, st: BakeState) -> None:
    assert st.altitude is not None
    if st.climate is not None:
        assert st.terrain is not None
        sea = sea_altitude(preset.planet.radius, st.terrain)
        faces: dict[int, np.ndarray] = {}
        st.planet_lods = []
        for n in preset.planet.lods:
            sphere = st.spheres[n]
            alt = st.altitude[: sphere.vertices.shape[0]]
            mesh, faces[n] = climate_mesh(sphere, alt, preset, st.climate, sea)
            st.planet_lods.append(mesh)
        st.biomes = Biomes(st.climate.params.names, faces)
        return
    st.planet_lods = [
        planet_mesh(st.spheres[n], st.altitude[: st.spheres[n].vertices.shape[0]], preset)
        for n in preset.planet.lods
    ]


def ocean_mesh(sphere: Icosphere, radius: float, shading: str) -> TriMesh:
    """A sphere of ``radius`` with outward normals, no vertex colours."""
    positions = sphere.vertices * radius
    if shading == "smooth":
        return make_mesh(positions, sphere.vertices, None, sphere.faces)
    return flat_mesh(positions, sphere.faces)


def _stage_ocean(preset: Preset, st: BakeState) -> None:
    if preset.ocean.enabled:
        assert st.terrain is not None  # the terrain stage ran
        radius = sea_altitude(preset.planet.radius, st.terrain)
        st.ocean = ocean_mesh(st.spheres[preset.ocean.level], radius, preset.ocean.shading)


def screen_coverage(levels: tuple[int, ...]) -> tuple[float, ...]:
    """MSFT_screencoverage hints: LOD i shown while the planet covers more than c_i.

    Each level down has a quarter of the faces, so the threshold halves per
    level (the triangle's on-screen size stays about constant); the last is 0.
    """
    top = levels[0]
    cov = [round(math.ldexp(1.0, n - top - 1), 6) for n in levels]
    cov[-1] = 0.0
    return tuple(cov)


def _sorted_keys(data: Any) -> Any:
    """JSON data with every mapping's keys in sorted order (lists keep theirs)."""
    if isinstance(data, dict):
        return {k: _sorted_keys(data[k]) for k in sorted(data)}
    if isinstance(data, list):
        return [_sorted_keys(v) for v in data]
    return data


def _stage_decorate(preset: Preset, st: BakeState) -> None:
    st.instancers = []
    sections = active_sections(preset)  # asked once, handed down
    if not sections:
        return  # nothing to place: not even the highest vertex is needed
    # Instances stand on the most detailed exported LOD: the surface engines draw.
    level = preset.planet.lods[0]
    # The highest exported vertex, from the LOD's own float32 positions: the
    # same values as its corners, without a float64 copy of every triangle.
    sphere = st.spheres[level]
    assert st.altitude is not None  # the terrain stage ran
    corners = (sphere.vertices * st.altitude[: len(sphere.vertices), None]).astype(np.float32)
    # Column by column, x + y then + z: the order of numpy's sum over the last axis;
    # the square root of the largest square is the largest root (sqrt is monotonic).
    x, y, z = (corners[:, k].astype(np.float64) for k in range(3))
    top = float(np.sqrt(((x * x + y * y) + z * z).max()))
    # Only ground layers stand on the surface (an indexed LOD's triangles are a copy).
    ground = needs_surface(sections)
    surface = st.planet_lods[0].triangles() if ground else np.zeros((0, 3, 3), np.float32)
    assert st.terrain is not None
    radius = preset.planet.radius
    world = World(
        seed=preset.seed,
        radius=radius,
        terrain=st.terrain,
        sea_radius=sea_altitude(radius, st.terrain) if preset.ocean.enabled else None,
        asset_lods=tuple(preset.output.asset_lods),
        surface=surface,
        level=level,
        terrain_top=top,
        face_biome=None if st.biomes is None else st.biomes.faces[level],
        biome_names=() if st.biomes is None else st.biomes.names,
        water=np.concatenate([n.mesh.triangles() for n in st.water]) if st.water else None,
    )
    warn = st.warnings.append
    st.instancers = list(decorate(sections, world, lambda text: warn(f"{preset.name}: {text}")))


def collider_level(faces: int, lod0: int) -> int:
    """The finest icosphere level with at most ``faces`` faces (20 * 4**n), at most
    ``lod0`` (a proxy is never finer than the render mesh)."""
    level = 0
    while level < lod0 and 20 * 4 ** (level + 1) <= faces:
        level += 1
    return level


# Convex pieces (targets whose engine reads only those): one per face of the
# icosphere this many levels above the proxy's, 16 proxy faces each.
PIECE_LEVELS = 2


def _stage_colliders(preset: Preset, st: BakeState) -> None:
    # The planet's proxy and one convex hull per prototype (Collider.tolerance: the
    # planet's in planet radii, a prototype's in its own frame, which does not depend
    # on the planet's radius); how they are named and placed is the writers' (target).
    st.colliders = []
    if not preset.output.colliders:
        return
    from .geometry import collider as geo
    from .targets.colliders import naming

    assert st.altitude is not None  # the terrain stage ran
    lod0 = preset.planet.lods[0]
    sphere = st.spheres[lod0]
    level = collider_level(preset.output.collider_faces, lod0)
    radius = preset.planet.radius
    if naming(preset.target.colliders).convex_only:
        patch = max(0, level - PIECE_LEVELS)
        pieces, gap = geo.planet_pieces(
            sphere.vertices, sphere.faces, st.altitude, lod0, level, patch
        )
        st.colliders.append(Collider("planet", tuple(pieces), True, gap / radius))
    else:
        mesh, gap = geo.planet_trimesh(sphere.vertices, sphere.faces, st.altitude, lod0, level)
        st.colliders.append(Collider("planet", (mesh,), False, gap / radius))
    protos = {p.name: p for inst in st.instancers for p in inst.prototypes}  # first of each name
    # One hull per prototype on every core: the kernels and numpy's large array
    # operations release the GIL; map keeps the prototypes' order.
    workers = max(1, min(len(protos), os.cpu_count() or 1, 4))
    with ThreadPoolExecutor(workers) as pool:
        hulls = list(pool.map(lambda p: geo.hull_mesh(p.mesh), protos.values()))
    for name, (hull, gap) in zip(protos, hulls, strict=True):
        st.colliders.append(Collider(name, (hull,), True, gap))


def _stage_materials(preset: Preset, st: BakeState) -> None:
    used = {preset.assign.terrain: True}
    if st.ocean is not None:
        used.setdefault(preset.assign.ocean, False)
    for node in st.water:
        used.setdefault(node.material, False)
    for inst in st.instancers:
        for proto in inst.prototypes:
            used.setdefault(proto.material, proto.mesh.colors is not None)
    st.materials = resolve_materials(preset, used, preset.source_dir)


def _stage_texcoords(preset: Preset, st: BakeState) -> None:
    # Meshes whose material samples a texture need TEXCOORD_0.
    if st.materials[preset.assign.terrain].texture is not None:
        st.planet_lods = [with_uvs(m) for m in st.planet_lods]
    if st.ocean is not None and st.materials[preset.assign.ocean].texture is not None:
        st.ocean = with_uvs(st.ocean)


def albedo_material(terrain: Material, png: bytes) -> Material:
    """The terrain material with the baked texture in place of vertex colours."""
    return replace(
        terrain,
        name=f"{terrain.name}_albedo",
        diffuse=(1.0, 1.0, 1.0),
        vertex_colors=False,
        base=None,
        overrides=(),
        texture=Texture(f"{terrain.name}_albedo.png", png, "image/png"),
    )


def _stage_albedo(preset: Preset, st: BakeState) -> None:
    cfg = preset.albedo
    if not cfg.enabled:
        return
    from .texturing.albedo import bake_albedo

    level = preset.planet.lods[cfg.lod]
    sphere = st.spheres[level]
    assert st.altitude is not None  # the terrain stage ran
    alt = st.altitude[: sphere.vertices.shape[0]]
    lod_mesh = st.planet_lods[cfg.lod]
    assert lod_mesh.colors is not None  # planet LODs are always coloured
    # The LOD's own colours, per face corner (the soup's or the indexed mesh's).
    colors = lod_mesh.colors if lod_mesh.indices is None else lod_mesh.colors[lod_mesh.indices]
    corner_rgb = np.asarray(colors, dtype=np.float64).reshape(-1, 3, 3)
    mesh, png = bake_albedo(sphere.vertices * alt[:, None], sphere.faces, corner_rgb, cfg.size)
    material = albedo_material(st.materials[preset.assign.terrain], png)
    st.materials[material.name] = material
    st.standalone.append(
        MeshNode("planet_albedo", mesh, material.name, levels=(level,), role=Role.ALBEDO)
    )


def surface_maps(preset: Preset, st: BakeState) -> SurfaceMaps | None:
    """What the maps writer samples (``output.maps``), or None when it is off: the
    terrain stage's height function and the shade stage's palette, as functions, and
    where the bake went beyond them (erosion, rivers, a climate) LOD0's own part."""
    cfg = preset.output.maps
    if cfg is None or st.terrain is None:
        return None
    terrain = st.terrain
    radius, seed = preset.planet.radius, preset.seed
    low, high = palette_span(preset)
    palette = preset.palette.params()

    def altitude(unit: np.ndarray) -> np.ndarray:
        return altitudes(heights(unit, terrain, seed), radius, terrain)

    def color(alt: np.ndarray) -> np.ndarray:
        return color_by_altitude(alt, low, high, palette)

    bottom, top = altitude_range(radius, terrain)
    mesh = None
    assert st.altitude is not None and st.function_altitude is not None
    delta = st.altitude - st.function_altitude
    if delta.any() or st.biomes is not None:
        level = preset.planet.lods[0]
        sphere = st.spheres[level]
        colors = biome = None
        if st.biomes is not None:
            lod0 = st.planet_lods[0]
            assert lod0.colors is not None  # planet LODs are always coloured
            corners = lod0.colors if lod0.indices is None else lod0.colors[lod0.indices]
            colors = np.asarray(corners, dtype=np.float64).reshape(-1, 3, 3)
            biome = st.biomes.faces[level]
        mesh = MapMesh(
            level,
            sphere.faces,
            delta if delta.any() else None,
            colors,
            biome,
            st.biomes.names if st.biomes is not None else (),
        )
    return SurfaceMaps(
        tuple(cfg.kinds), cfg.projection, cfg.size, altitude, color, bottom, top, mesh
    )


# How far below the terrain's lowest possible altitude a thick tile's walls reach, in
# planet radii: every wall has height, even under the lowest tile.
TILE_BASE_DEPTH = 0.01


def _stage_tiles(preset: Preset, st: BakeState) -> None:
    # The tiles sample the height function (as the maps do) at each tile's centre and
    # corners, at any level, coarser or finer than the planet's LODs; where the bake
    # changed LOD0 beyond it (erosion, carved beds, filled depressions) the change is
    # interpolated on LOD0's faces as the maps take it, so a tile is where the planet is.
    cfg = preset.output.tiles
    if cfg is None:
        return
    from .geometry.icosphere import icosphere, locate_weights
    from .geometry.tiles import corner_sums, goldberg, tile_mesh

    assert st.terrain is not None and st.altitude is not None
    assert st.function_altitude is not None
    terrain, radius = st.terrain, preset.planet.radius
    tiling = goldberg(st.spheres.get(cfg.level) or icosphere(cfg.level))
    delta = st.altitude - st.function_altitude
    level0 = preset.planet.lods[0]
    lod0 = st.spheres[level0]  # its faces' corners: what locate_weights weighs

    def altitude(unit: np.ndarray) -> np.ndarray:
        alt = altitudes(heights(unit, terrain, preset.seed), radius, terrain)
        if delta.any():
            face, w = locate_weights(unit, level0)
            d = delta[lod0.faces[face]]
            alt = alt + ((w[:, 0] * d[:, 0] + w[:, 1] * d[:, 1]) + w[:, 2] * d[:, 2])
        return alt

    # A tile's centre is the icosphere vertex of its id: at a level the bake has, its
    # altitude is already known (the coarser levels' vertices are a prefix).
    known = cfg.level <= level0
    centre_alt = st.altitude[: tiling.count] if known else altitude(tiling.centres)
    corner_alt = altitude(tiling.corners)
    mean = (centre_alt + corner_sums(tiling, corner_alt)) / (tiling.degrees + 1.0)
    sea = sea_altitude(radius, terrain)
    land = mean > sea if preset.ocean.enabled else np.ones(tiling.count, bool)
    low, high = palette_span(preset)
    palette = preset.palette.params()
    colors = color_by_altitude(mean, low, high, palette)
    biome = names = None
    if st.climate is not None:  # tile i is the finest level's vertex i (validated)
        from .terrain import climate as cl

        params = st.climate.params
        t = st.climate.temperature[: tiling.count]
        m = st.climate.moisture[: tiling.count]
        flat = np.ones(tiling.count)  # a tile has no slope: never rock
        ocean_alt = sea if preset.ocean.enabled else None
        biome = cl.biome_indices(t, m, mean, flat, ocean_alt, params)
        names = params.names
        dry = np.flatnonzero(biome != len(params.biomes) + 1)
        if dry.size:
            colors[dry] = cl.land_colors(
                t[dry], m[dry], mean[dry], biome[dry], sea, high, params, palette.blend
            )
    if cfg.style == "thick":
        # below every top even where the bake went under the height function's bound
        bottom = min(altitude_range(radius, terrain)[0], float(mean.min()))
        base = bottom - TILE_BASE_DEPTH * radius
        positions, triangles, owner = tile_mesh(tiling, mean, mean[tiling.owner], base)
    else:
        positions, triangles, owner = tile_mesh(tiling, centre_alt, corner_alt)
    st.tiles = Tiles(
        tiling,
        cfg.style,
        mean,
        land,
        biome,
        names,
        colors,
        radius,
        sea,
        positions.astype(np.float32),
        triangles.astype(np.uint32),
        owner.astype(np.uint32),
        face_normals(positions, triangles).astype(np.float32),
    )


def _stage_assemble(preset: Preset, st: BakeState) -> None:
    planet = MeshNode(
        name="planet",
        mesh=st.planet_lods[0],
        material=preset.assign.terrain,
        lods=tuple(st.planet_lods[1:]),
        coverage=screen_coverage(preset.planet.lods) if len(st.planet_lods) > 1 else (),
        levels=tuple(preset.planet.lods),
        role=Role.PLANET,
    )
    nodes = [planet]
    if st.ocean is not None:
        nodes.append(
            MeshNode(
                "ocean",
                st.ocean,
                preset.assign.ocean,
                levels=(preset.ocean.level,),
                role=Role.OCEAN,
            )
        )
    nodes.extend(st.water)
    target = preset.target
    metadata = {
        "generator": f"planetbake {__version__}",
        "seed": preset.seed,
        # What every file of the bake promises (check verifies it); not the formats,
        # which say what else was written beside the file.
        "target": target.promises(),
        # Everything that shapes the geometry; not `output`, so a glb's bytes
        # do not depend on which other formats were written beside it. Keys sorted
        # at every level: the same preset gives the same bytes however its file
        # orders them (a catalogue's pool and its farm lines included).
        "preset": _sorted_keys({k: v for k, v in preset.canonical().items() if k != "output"}),
    }
    st.scene = Scene(
        preset.name,
        tuple(nodes),
        st.materials,
        metadata,
        tuple(st.standalone),
        tuple(st.instancers),
        target,
        tuple(st.colliders),
        surface_maps(preset, st),
        tuple(st.warnings),
        biomes=st.biomes,
        water=st.water_summary,
        tiles=st.tiles,
    )


STAGES: list[tuple[str, Callable[[Preset, BakeState], None]]] = [
    ("icosphere", _stage_icospheres),
    ("terrain", _stage_terrain),
    ("erosion", _stage_erosion),
    ("climate", _stage_climate),
    ("rivers", _stage_rivers),
    ("shade", _stage_shade),
    ("ocean", _stage_ocean),
    ("decorate", _stage_decorate),
    ("colliders", _stage_colliders),
    ("materials", _stage_materials),
    ("texcoords", _stage_texcoords),
    ("albedo", _stage_albedo),
    ("tiles", _stage_tiles),
    ("assemble", _stage_assemble),
]


def bake(preset: Preset, on_stage: StageCallback | None = None) -> Scene:
    """Run every stage for ``preset`` and return the in-memory Scene.

    Refuses (ResourceError) a preset whose estimated peak memory exceeds what
    the machine has, before allocating anything. ``on_stage(name, seconds)``
    is called after each stage.
    """
    check_memory(preset)
    st = BakeState()
    for name, fn in STAGES:
        t0 = time.perf_counter()
        fn(preset, st)
        if on_stage is not None:
            on_stage(name, time.perf_counter() - t0)
    assert st.scene is not None
    return st.scene


__all__ = ["STAGES", "bake", "climate_mesh", "face_normals", "planet_mesh", "screen_coverage"]
