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
    materials: by name, in output order; metadata: JSON-ready data for the
    asset's extras (preset, seed, generator) so any file can be regenerated.
    """

    name: str
    nodes: tuple[MeshNode, ...]
    materials: dict[str, Material]
    metadata: dict = field(default_factory=dict)

    def node(self, name: str) -> MeshNode:
        return next(n for n in self.nodes if n.name == name)

    def lod_scene(self, node_name: str, lod: int) -> Scene:
        """A scene holding only LOD ``lod`` of node ``node_name`` (for the per-LOD files)."""
        src = self.node(node_name)
        single = replace(src, name=f"{src.name}_LOD{lod}", mesh=src.chain[lod], lods=(),
                         coverage=(), levels=src.levels[lod : lod + 1])  # fmt: skip
        materials = {src.material: self.materials[src.material]}
        return Scene(single.name, (single,), materials, {**self.metadata, "lod": lod})
