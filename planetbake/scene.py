"""The in-memory scene that generators assemble and writers serialise.

Plain frozen containers: nodes with a mesh, optionally a LOD chain, and the
materials they name. Writers read a Scene and never generate geometry.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from .geometry.mesh import TriMesh
from .materials import Material


@dataclass(frozen=True, eq=False)
class MeshNode:
    """A named mesh with its material.

    lods: coarser versions of ``mesh`` (LOD1, LOD2, ...), most detailed first;
    ``mesh`` itself is LOD0. coverage: screen-coverage hint per level,
    len(lods) + 1 entries, decreasing (MSFT_lod's MSFT_screencoverage).
    levels: the subdivision level of each entry, LOD0 first (for reports).
    """

    name: str
    mesh: TriMesh
    material: str
    lods: tuple[TriMesh, ...] = ()
    coverage: tuple[float, ...] = ()
    levels: tuple[int, ...] = ()

    @property
    def chain(self) -> tuple[TriMesh, ...]:
        """Every LOD, LOD0 first."""
        return (self.mesh, *self.lods)


@dataclass(frozen=True, eq=False)
class Scene:
    """What a bake produced.

    name: the preset name; nodes: top-level nodes in output order;
    materials: by name, bases before their instances; metadata: JSON-ready
    data for the asset's extras (preset, seed, generator) so any file can be
    regenerated; standalone: nodes written only as files of their own (for
    example the albedo-baked planet), not part of the main scene.
    """

    name: str
    nodes: tuple[MeshNode, ...]
    materials: dict[str, Material]
    metadata: dict = field(default_factory=dict)
    standalone: tuple[MeshNode, ...] = ()

    def node(self, name: str) -> MeshNode:
        return next(n for n in (*self.nodes, *self.standalone) if n.name == name)

    def subset(self, nodes: tuple[MeshNode, ...], name: str, **metadata: object) -> Scene:
        """A scene of just ``nodes``, with their materials and those materials' bases."""
        keep: set[str] = set()
        for n in nodes:
            m: str | None = n.material
            while m is not None and m not in keep:
                keep.add(m)
                m = self.materials[m].base
        materials = {k: v for k, v in self.materials.items() if k in keep}
        return Scene(name, nodes, materials, {**self.metadata, **metadata})

    def lod_scene(self, node_name: str, lod: int) -> Scene:
        """A scene holding only LOD ``lod`` of node ``node_name`` (for the per-LOD files)."""
        src = self.node(node_name)
        single = replace(src, name=f"{src.name}_LOD{lod}", mesh=src.chain[lod], lods=(),
                         coverage=(), levels=src.levels[lod : lod + 1])  # fmt: skip
        return self.subset((single,), single.name, lod=lod)
