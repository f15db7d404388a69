"""The glTF reader moved to planetbake/gltf/ (reader.py, walk.py, transforms.py);
these names are re-exported for code written before the move."""

from __future__ import annotations

from ..gltf.extensions.gpu_instancing import Instances
from ..gltf.reader import GltfError, GltfFile, load, read_accessor
from ..gltf.transforms import local_matrix, quat_matrices, transform_points
from ..gltf.walk import Draw, draws, lod_count

__all__ = [
    "Draw",
    "GltfError",
    "GltfFile",
    "Instances",
    "draws",
    "load",
    "local_matrix",
    "lod_count",
    "quat_matrices",
    "read_accessor",
    "transform_points",
]
