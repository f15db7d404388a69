"""Registers the glTF writers ("glb", "gltf"); the writer itself is planetbake/gltf/writer.py."""

from __future__ import annotations

from ..gltf.writer import material_json, to_glb, to_gltf
from . import register

register("glb", to_glb)
register("gltf", to_gltf)

__all__ = ["material_json", "to_glb", "to_gltf"]
