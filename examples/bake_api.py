"""Bake a preset through the library API instead of the CLI.

    .venv/bin/python examples/bake_api.py [PRESET [OUT_ROOT]]

Without arguments it bakes ``custom.yaml`` beside this file into ``./out``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import planetbake

DEFAULT_PRESET = Path(__file__).resolve().with_name("custom.yaml")


def main(preset_path: str | Path = DEFAULT_PRESET, out_root: str | Path = "out") -> None:
    preset = planetbake.load_preset(preset_path)
    scene = planetbake.bake(preset)  # the in-memory Scene: nodes, LOD chains, materials
    planet = scene.node("planet")
    for lod, mesh in enumerate(planet.chain):
        print(f"LOD{lod}: {mesh.vertex_count:,} vertices, {mesh.face_count:,} faces")
    for inst in scene.instancers:
        print(f"{inst.name}: {inst.count:,} {inst.role} instances of {len(inst.prototypes)} meshes")
    result = planetbake.write_outputs(scene, preset, out_root)
    print(f"wrote {result.folder}: {', '.join(result.files)}")


if __name__ == "__main__":
    if len(sys.argv) > 3:
        sys.exit(f"usage: {sys.argv[0]} [PRESET [OUT_ROOT]]")
    main(*sys.argv[1:3])
