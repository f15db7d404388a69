"""Bake a preset through the library API instead of the CLI.

.venv/bin/python examples/bake_api.py examples/custom.yaml out
"""

from __future__ import annotations

import sys

import planetbake


def main(preset_path: str, out_root: str) -> None:
    preset = planetbake.load_preset(preset_path)
    scene = planetbake.bake(preset)  # the in-memory Scene: nodes, LOD chains, materials
    planet = scene.node("planet")
    for lod, mesh in enumerate(planet.chain):
        print(f"LOD{lod}: {mesh.vertex_count:,} vertices, {mesh.face_count:,} faces")
    result = planetbake.write_outputs(scene, preset, out_root)
    print(f"wrote {result.folder}: {', '.join(result.files)}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
