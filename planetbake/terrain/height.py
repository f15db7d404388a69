"""The terrain height function: weighted fractal noise layers over the unit sphere.

The same function is evaluated for every LOD, at the unit-sphere vertex
positions, so a vertex shared by two levels gets bit-identical heights.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..noise.fractal import FractalParams, fractal
from ..rng import permutation

if TYPE_CHECKING:  # the preset model imports the layer kinds, which import this module
    from ..preset.model import Terrain


def heights(unit: np.ndarray, terrain: Terrain, seed: int) -> np.ndarray:
    """Height in [-1, 1] at unit-sphere points.

    unit: (n, 3) float64, unit length. Returns (n,) float64:
    clamp(scale * sum(w_i * layer_i) / sum|w_i| + offset, -1, 1).
    Each layer draws its own permutation from (seed, "terrain", index).
    """
    total = np.zeros(unit.shape[0])
    norm = 0.0
    for i, layer in enumerate(terrain.layers):
        params = FractalParams(
            octaves=layer.octaves,
            frequency=layer.frequency,
            lacunarity=layer.lacunarity,
            persistence=layer.persistence,
            offset=layer.offset,
            gain=layer.gain,
        )
        perm = permutation(seed, "terrain", i)
        total += layer.weight * fractal(layer.kind, unit, perm, params)
        norm += abs(layer.weight)
    if norm == 0.0:
        norm = 1.0
    return np.clip(terrain.scale * (total / norm) + terrain.offset, -1.0, 1.0)


def altitudes(h: np.ndarray, radius: float, terrain: Terrain) -> np.ndarray:
    """Distance from the centre, (n,) float64: radius * (1 + h * max_deformation)."""
    return radius * (1.0 + h * terrain.max_deformation)


def sea_altitude(radius: float, terrain: Terrain) -> float:
    """Distance from the centre of the sea surface."""
    return radius * (1.0 + terrain.sea_level * terrain.max_deformation)


def altitude_range(radius: float, terrain: Terrain) -> tuple[float, float]:
    """The lowest and highest altitude the height function can reach."""
    return radius * (1.0 - terrain.max_deformation), radius * (1.0 + terrain.max_deformation)
