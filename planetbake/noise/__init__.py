"""Improved Perlin noise and Musgrave's fractal sums, vectorised over points."""

from . import terrace as _terrace  # noqa: F401  (registers the terraced kind)
from .fractal import FRACTALS
from .perlin import perlin3

__all__ = ["FRACTALS", "perlin3"]
