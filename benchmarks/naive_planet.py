"""The planet as a user would script it without planetbake: the yardstick of run.py.

trimesh's icosphere, displaced along the radial normal by pyfastnoiselite's
ridged fractal Perlin noise, coloured per vertex from height bands and exported
with trimesh's glb writer. One indexed mesh with smooth shading, one LOD, no
ocean, no USD: the least a script does to get a noisy coloured planet on disk,
so planetbake's full bake (flat-shaded LOD chain, ocean, glb and usdc) is timed
against the shortest path to a comparable file.

Usage: ``.venv/bin/python benchmarks/naive_planet.py [--level 8] [--out planet.glb]``
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import trimesh
from pyfastnoiselite.pyfastnoiselite import FastNoiseLite, FractalType, NoiseType

MAX_DEFORMATION = 0.12  # planet radii, as planetbake's default terrain
# Height bands (upper edge in [-1, 1], sRGB colour), lowest first.
BANDS = [
    (-0.3, (15, 42, 90)),
    (0.0, (31, 95, 160)),
    (0.05, (232, 217, 160)),
    (0.35, (95, 160, 64)),
    (0.6, (58, 122, 48)),
    (0.8, (122, 106, 88)),
    (1.0, (244, 244, 244)),
]


def naive_planet(level: int = 8, seed: int = 1) -> bytes:
    """A displaced, vertex-coloured icosphere of subdivision ``level`` as glb bytes."""
    sphere = trimesh.creation.icosphere(subdivisions=level)
    fnl = FastNoiseLite(seed=seed)
    fnl.noise_type = NoiseType.NoiseType_Perlin
    fnl.fractal_type = FractalType.FractalType_Ridged
    fnl.fractal_octaves = 12  # planetbake's default: 7 hetero + 5 ridged octaves
    fnl.frequency = 1.5
    coords = np.ascontiguousarray(sphere.vertices.T, dtype=np.float32)
    height = np.clip(fnl.gen_from_coords(coords).astype(np.float64), -1.0, 1.0)
    vertices = sphere.vertices * (1.0 + MAX_DEFORMATION * height)[:, None]
    edges = np.array([edge for edge, _ in BANDS])
    palette = np.array([rgb + (255,) for _, rgb in BANDS], dtype=np.uint8)
    colors = palette[np.minimum(np.searchsorted(edges, height), len(BANDS) - 1)]
    mesh = trimesh.Trimesh(vertices, sphere.faces, vertex_colors=colors, process=False)
    return mesh.export(file_type="glb")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--level", type=int, default=8, help="subdivision level (default 8)")
    parser.add_argument("--out", type=Path, default=Path("planet.glb"), help="output glb")
    args = parser.parse_args(argv)
    args.out.write_bytes(naive_planet(args.level))
    return 0


if __name__ == "__main__":
    sys.exit(main())
