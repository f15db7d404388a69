"""The in-memory scene that generators assemble and writers serialise.

Plain frozen containers: nodes with a mesh, optionally a LOD chain, and the
materials they name. Writers read a Scene and never generate geometry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

import numpy as np

from .geometry.instances import Instances  # the container itself: no asset generator loads
from .geometry.mesh import TriMesh
from .geometry.tiles import Tiling
from .materials import Material
from .targets import DEFAULT, TARGETS, Target


class Role(StrEnum):
    """What a node is for. Writers record it in the files (glTF ``extras``, USD
    ``customData``) so that ``check``, ``preview`` and engines' import scripts
    read roles, never node names (a species named "ringwood" is no ring)."""

    PLANET = "planet"  # the terrain with its LOD chain
    OCEAN = "ocean"  # the sea-level sphere
    ALBEDO = "albedo"  # the UV-mapped, textured planet LOD
    PROTOTYPE = "prototype"  # a mesh copied by an instancer
    GROUND = "ground"  # instances standing on the surface (trees, rocks)
    AIRBORNE = "airborne"  # instances floating above it (clouds)
    RING = "ring"  # instances orbiting in the ring plane
    COLLIDER = "collider"  # collision geometry, never drawn
    RIVER = "river"  # river ribbons on the surface
    LAKE = "lake"  # lake surfaces, flat at their spill levels
    TILES = "tiles"  # the hex tiles of output.tiles (tiles.glb), one mesh


@dataclass(frozen=True, eq=False)
class MeshNode:
    """A named mesh with its material.

    lods: coarser versions of ``mesh`` (LOD1, LOD2, ...), most detailed first;
    ``mesh`` itself is LOD0. coverage: screen-coverage hint per level,
    len(lods) + 1 entries, decreasing (MSFT_lod's MSFT_screencoverage).
    levels: the subdivision level of each entry, LOD0 first (for reports).
    role: what the node is for (a Role).
    """

    name: str
    mesh: TriMesh
    material: str
    lods: tuple[TriMesh, ...] = ()
    coverage: tuple[float, ...] = ()
    levels: tuple[int, ...] = ()
    role: Role = Role.PROTOTYPE

    @property
    def chain(self) -> tuple[TriMesh, ...]:
        """Every LOD, LOD0 first."""
        return (self.mesh, *self.lods)


@dataclass(frozen=True, eq=False)
class Instancer:
    """Copies of prototype meshes placed by transforms (GPU instancing in engines).

    prototypes: the meshes copied, each with its material (and LOD chain, which
    the standalone asset files carry); instances: their placements, the one
    container of placed copies (``assets.transforms.Instances``: positions
    (n, 3) float32 in the parent's frame, rotations (n, 4) float32 unit
    quaternions x y z w, scales (n, 3) float32, prototypes (n,) int32 index
    into ``prototypes``); role: where the instances are (Role.GROUND,
    Role.AIRBORNE or Role.RING).
    """

    name: str
    prototypes: tuple[MeshNode, ...]
    instances: Instances
    role: Role = Role.GROUND

    @property
    def proto_indices(self) -> np.ndarray:
        return self.instances.prototypes

    @property
    def positions(self) -> np.ndarray:
        return self.instances.positions

    @property
    def rotations(self) -> np.ndarray:
        return self.instances.rotations

    @property
    def scales(self) -> np.ndarray:
        return self.instances.scales

    @property
    def count(self) -> int:
        return self.instances.count


def make_instancer(
    name: str,
    prototypes: tuple[MeshNode, ...],
    proto_indices: np.ndarray,
    positions: np.ndarray,
    rotations: np.ndarray,
    scales: np.ndarray,
    role: Role = Role.GROUND,
) -> Instancer:
    """An Instancer with canonical dtypes and read-only arrays (rotations as given)."""
    arrays = [
        np.ascontiguousarray(positions, dtype=np.float32).reshape(-1, 3),
        np.ascontiguousarray(rotations, dtype=np.float32).reshape(-1, 4),
        np.ascontiguousarray(scales, dtype=np.float32).reshape(-1, 3),
        np.ascontiguousarray(proto_indices, dtype=np.int32),
    ]
    for a in arrays:
        a.setflags(write=False)
    return Instancer(name, prototypes, Instances(*arrays), role=role)


@dataclass(frozen=True, eq=False)
class Collider:
    """Collision geometry standing for one render mesh; never drawn.

    owner: the name of the MeshNode (for example "planet") or instancer
    prototype it stands for; pieces: closed triangle meshes in the owner's
    frame, one when ``convex`` is False (a simplified mesh), the convex
    pieces otherwise; tolerance: the largest distance measured between the
    pieces' surface and the owner's LOD0 surface, in planet radii for a node of
    the scene (the planet), in the prototype's own frame for a prototype (an
    instance's scale applies; the planet's radius does not enter). Writers
    name the pieces after the target's collider naming
    (``targets.colliders``) and mark them Role.COLLIDER.
    """

    owner: str
    pieces: tuple[TriMesh, ...]
    convex: bool
    tolerance: float


@dataclass(frozen=True, eq=False)
class MapMesh:
    """What the maps read from the finest level where the bake made the surface more
    than the height function (``SurfaceMaps.mesh``): a pixel's value there is
    interpolated on the face its direction falls in (``geometry.icosphere.locate``),
    by the direction's barycentric weights on the face's unit corners.

    level: the icosphere level of LOD0 (its faces are that level's); faces (F, 3)
    int64 that level's; delta: (V,) float64 the altitude the
    bake added to the height function at each vertex (erosion, carved beds, filled
    depressions: 0 elsewhere), or None; colors: (F, 3, 3) float64 linear RGB of each
    face's corners in LOD0 (with a climate: the biomes' colours), or None; biome:
    (F,) uint8 each face's index into ``names`` (with a climate), or None.
    """

    level: int
    faces: np.ndarray
    delta: np.ndarray | None = None
    colors: np.ndarray | None = None
    biome: np.ndarray | None = None
    names: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class SurfaceMaps:
    """The maps a bake writes (``output.maps``): the surface as functions of direction,
    which the maps writer samples pixel by pixel (never the mesh's vertices alone).

    kinds: names of ``formats.MAP_KINDS``, in the preset's order; projection: a
    name of ``formats.PROJECTIONS``; size: the image's (or a face's) width in
    pixels; altitude: unit directions (n, 3) float64 -> distances from the centre
    (n,) float64, the very function the planet's vertices were displaced by;
    color: altitudes (n,) float64 -> linear RGB (n, 3) float64, the palette the
    planet's vertices were coloured by; low, high: the altitudes stored as 0 and
    65535 in the height map (the height function's bounds, so every sample fits);
    mesh: what the bake changed beyond the height function and the palette (erosion,
    rivers, a climate's biomes and colours), or None when nothing did.
    """

    kinds: tuple[str, ...]
    projection: str
    size: int
    altitude: Callable[[np.ndarray], np.ndarray]
    color: Callable[[np.ndarray], np.ndarray]
    low: float
    high: float
    mesh: MapMesh | None = None


@dataclass(frozen=True, eq=False)
class Biomes:
    """The biome of every face of the planet's LODs (``climate`` in the preset).

    names: every biome index's name (the preset's table, then ``rock`` and
    ``ocean``); faces: level -> (F,) uint8 the biome of each face of that LOD's
    icosphere, in its face order (the manifest's counts, the ground layers'
    ``biomes``). The meshes carry theirs per vertex (``TriMesh.biome``), which the
    writers put in the files.
    """

    names: tuple[str, ...]
    faces: dict[int, np.ndarray]

    def face_counts(self, level: int) -> dict[str, int]:
        """Faces of each biome at ``level``, in the names' order."""
        counts = np.bincount(self.faces[level], minlength=len(self.names))
        return {name: int(c) for name, c in zip(self.names, counts, strict=False)}


@dataclass(frozen=True, eq=False)
class Tiles:
    """The hex tiles a bake writes (``output.tiles``): the tiling and what each tile is.

    tiling: the Goldberg dual (``geometry.tiles``); style: "flat" or "thick";
    altitude: (T,) float64 each tile's mean altitude (the surface at its centre and
    corners, equal weights: the height function and LOD0's changes to it); land: (T,) bool, above the sea (every tile
    without an ocean); biome: (T,) uint8 indices into ``biome_names`` with a
    climate, else None; colors: (T, 3) float64 linear RGB, the palette's (or the
    biome's) colour at the tile's altitude; radius and sea: the planet's radius
    and the sea's altitude. The mesh: positions (n, 3) float32, triangles (m, 3)
    uint32 counter-clockwise seen from outside, vertex_tile (n,) uint32 the tile of
    each vertex (tile-major: a tile's vertices, then the next tile's), normals (m, 3)
    float32 each triangle's unit normal (USD's uniform normals; glTF's clients shade
    the triangles flat themselves).
    """

    tiling: Tiling
    style: str
    altitude: np.ndarray
    land: np.ndarray
    biome: np.ndarray | None
    biome_names: tuple[str, ...] | None
    colors: np.ndarray
    radius: float
    sea: float
    positions: np.ndarray
    triangles: np.ndarray
    vertex_tile: np.ndarray
    normals: np.ndarray


@dataclass(frozen=True)
class WaterSummary:
    """What the rivers stage made, for the manifest: rivers (their heads), their total
    length in planet radii, lakes and their surface area in planet radii squared."""

    rivers: int
    length: float
    lakes: int
    area: float


@dataclass(frozen=True, eq=False)
class Scene:
    """What a bake produced.

    name: the preset name; nodes: top-level nodes in output order;
    materials: by name, bases before their instances; metadata: JSON-ready
    data for the asset's extras (preset, seed, generator) so any file can be
    regenerated; standalone: nodes written only as files of their own (for
    example the albedo-baked planet, each asset with its LODs), not part of
    the main scene; instancers: scattered copies of prototype meshes;
    target: the resolved bake target whose choices the writers follow
    (``planetbake.targets``); colliders: collision proxies of the planet and
    of each prototype (``Collider``), written where ``target.colliders`` says;
    maps: what the maps writer samples (``output.maps``), None when it is off
    (a subset carries none: only the bake's own scene writes maps);
    warnings: one line each about what the bake did not do as asked (a layer
    that placed nothing), for the caller to show; never written into a file;
    biomes: the planet's biomes (``Biomes``) when the preset has a climate;
    water: the rivers' and lakes' summary when it has rivers;
    tiles: the hex tiles (``output.tiles``), None when it is off (a subset carries
    none: only the bake's own scene writes them).
    """

    name: str
    nodes: tuple[MeshNode, ...]
    materials: dict[str, Material]
    metadata: dict = field(default_factory=dict)
    standalone: tuple[MeshNode, ...] = ()
    instancers: tuple[Instancer, ...] = ()
    target: Target = field(default_factory=lambda: TARGETS[DEFAULT])
    colliders: tuple[Collider, ...] = ()
    maps: SurfaceMaps | None = None
    warnings: tuple[str, ...] = ()
    biomes: Biomes | None = None
    water: WaterSummary | None = None
    tiles: Tiles | None = None

    @property
    def instancing(self) -> str:
        """glTF instancing: "gpu" (EXT_mesh_gpu_instancing) or "nodes" (plain nodes)."""
        return self.target.instancing

    def with_target(self, target: Target | None = None, **changes: Any) -> Scene:
        """This scene for ``target`` (default: its own) with ``changes`` to the record."""
        return replace(self, target=replace(target or self.target, **changes))

    def node(self, name: str) -> MeshNode:
        return next(n for n in (*self.nodes, *self.standalone) if n.name == name)

    def prototypes(self) -> list[MeshNode]:
        """Every instancer prototype once (by name), in instancer order."""
        out: dict[str, MeshNode] = {}
        for inst in self.instancers:
            for proto in inst.prototypes:
                out.setdefault(proto.name, proto)
        return list(out.values())

    def subset(
        self,
        nodes: tuple[MeshNode, ...],
        name: str,
        instancers: tuple[Instancer, ...] = (),
        **metadata: object,
    ) -> Scene:
        """A scene of just ``nodes`` (and ``instancers``), with the materials they use,
        those materials' bases, and the colliders of those nodes and prototypes."""
        keep: set[str] = set()
        meshes = (*nodes, *(p for inst in instancers for p in inst.prototypes))
        for n in meshes:
            m: str | None = n.material
            while m is not None and m not in keep:
                keep.add(m)
                m = self.materials[m].base
        materials = {k: v for k, v in self.materials.items() if k in keep}
        owners = {n.name for n in meshes}
        colliders = tuple(c for c in self.colliders if c.owner in owners)
        return Scene(
            name,
            nodes,
            materials,
            {**self.metadata, **metadata},
            (),
            instancers,
            self.target,
            colliders,
            biomes=self.biomes,
            water=self.water,
        )

    def lod_scene(self, node_name: str, lod: int) -> Scene:
        """A scene holding only LOD ``lod`` of node ``node_name`` (for the per-LOD files)."""
        src = self.node(node_name)
        single = replace(
            src,
            name=f"{src.name}_LOD{lod}",
            mesh=src.chain[lod],
            lods=(),
            coverage=(),
            levels=src.levels[lod : lod + 1],
        )
        return self.subset((single,), single.name, lod=lod)
