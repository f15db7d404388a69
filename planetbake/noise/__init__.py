"""Improved Perlin noise and Musgrave's fractal sums, vectorised over points."""

from .fractal import FRACTALS, fractal
from .perlin import perlin3

__all__ = ["FRACTALS", "fractal", "perlin3"]
