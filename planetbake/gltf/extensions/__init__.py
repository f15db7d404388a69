"""One module per glTF extension planetbake writes, each with its write, read
and schema knowledge (glTF-Transform's one class per extension).

Each module defines ``NAME`` and ``SCHEMA`` (the extension object's properties,
for gltf/schema.py) and its own write and read functions. ``EXTENSIONS`` maps
names to modules; the schema check takes every spec from it.
"""

from __future__ import annotations

from types import ModuleType

from . import (
    emissive_strength,
    ext_mesh_features,
    ext_meshopt_compression,
    ext_structural_metadata,
    gpu_instancing,
    khr_mesh_quantization,
    msft_lod,
    node_visibility,
    specular,
)

EXTENSIONS: dict[str, ModuleType] = {
    m.NAME: m
    for m in (
        msft_lod,
        gpu_instancing,
        specular,
        emissive_strength,
        khr_mesh_quantization,
        ext_meshopt_compression,
        node_visibility,
        ext_mesh_features,
        ext_structural_metadata,
    )
}

__all__ = [
    "EXTENSIONS",
    "emissive_strength",
    "ext_mesh_features",
    "ext_meshopt_compression",
    "ext_structural_metadata",
    "gpu_instancing",
    "khr_mesh_quantization",
    "msft_lod",
    "node_visibility",
    "specular",
]
