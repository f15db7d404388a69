"""Improved Perlin noise and Musgrave's fractal sums, vectorised over points."""

from .fractal import FRACTALS
from .perlin import perlin3

__all__ = ["FRACTALS", "perlin3"]
