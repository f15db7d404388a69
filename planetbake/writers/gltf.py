"""Registers the glTF writers ("glb", "gltf"); the writer itself is planetbake/gltf/writer.py."""

from __future__ import annotations

from ..gltf.writer import glb_parts, material_json, to_glb, to_gltf
from ..scene import Scene
from . import register


def _prepare(scene: Scene) -> None:
    """The meshopt codec, for a target that compresses (writers.prepare)."""
    if scene.target.compression == "meshopt":
        import meshopt  # noqa: F401


register("glb", to_glb, _prepare, parts=glb_parts)
register("gltf", to_gltf, _prepare)

__all__ = ["material_json", "to_glb", "to_gltf"]
