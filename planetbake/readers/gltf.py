"""The glTF reader moved to planetbake/gltf/ (reader.py, walk.py, transforms.py,
extensions/); these names are re-exported for code written before the move."""

from __future__ import annotations

from ..gltf.extensions import msft_lod
from ..gltf.extensions.gpu_instancing import Instances
from ..gltf.reader import GltfError, GltfFile, Phong, load, material, read_accessor
from ..gltf.transforms import local_matrix, quat_matrices, transform_points
from ..gltf.walk import Draw, draws, lod_count
from ..gltf.walk import _roots as scene_roots


def lod_ids(node: dict) -> list[int]:
    """The MSFT_lod alternates of a node (coarser first), or []; non-integers dropped."""
    extensions = node.get("extensions") if isinstance(node, dict) else None
    if not isinstance(extensions, dict) or not isinstance(extensions.get(msft_lod.NAME), dict):
        return []
    ids = msft_lod.ids(node)
    return [i for i in ids if isinstance(i, int) and not isinstance(i, bool)]


__all__ = [
    "Draw",
    "GltfError",
    "GltfFile",
    "Instances",
    "Phong",
    "draws",
    "load",
    "local_matrix",
    "lod_count",
    "lod_ids",
    "material",
    "quat_matrices",
    "read_accessor",
    "scene_roots",
    "transform_points",
]
