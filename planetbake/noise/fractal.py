"""Fractal sums of improved Perlin noise: fBm and Musgrave's multifractals.

Every function takes points (n, 3) float64 and a ``FractalParams`` and returns
(n,) float64 in [-1, 1] (the range each docstring derives). Octave i samples
the noise at ``points * frequency * lacunarity**i`` with amplitude
``persistence**i``; the scale factors are built by repeated multiplication in
Python floats so that no libm ``pow`` enters the result.

Each sum is one compiled kernel (``kernels.py``) that runs all its octaves
over a block of points while it is in cache: an octave costs about one
``perlin3`` evaluation, with the same bits as summing ``perlin3`` calls in
numpy (the formulas below, in this order).

Registry: ``FRACTALS[name]`` maps a preset's ``kind`` to its function.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .perlin import as_points, doubled


@dataclass(frozen=True)
class FractalParams:
    """Parameters shared by the fractal sums (see ../shared/ASSETS.md).

    octaves: number of noise evaluations.
    frequency: lattice cells per unit of the input points at octave 0.
    lacunarity: frequency ratio between octaves (about 2).
    persistence: amplitude ratio between octaves (about 0.5).
    offset: hetero: height at which detail starts; ridged: ridge offset (about 1).
    gain: ridged only, how strongly one octave's ridges weight the next (about 2).
    steps: terraced only, the number of terraces (``noise.terrace``).
    """

    octaves: int = 6
    frequency: float = 1.0
    lacunarity: float = 2.0
    persistence: float = 0.5
    offset: float = 1.0
    gain: float = 2.0
    steps: int = 6


def _octaves(params: FractalParams) -> tuple[np.ndarray, np.ndarray, float]:
    """Frequency and amplitude per octave, (octaves,) float64 each, and the sum of amplitudes."""
    if params.octaves < 1:
        raise ValueError(f"a fractal sum needs at least one octave, got {params.octaves}")
    freqs, amps = [], []
    f, a, norm = params.frequency, 1.0, 0.0
    for _ in range(params.octaves):
        freqs.append(f)
        amps.append(a)
        norm += a  # in octave order, as the numpy sums did (not sum(): 3.12 compensates)
        f *= params.lacunarity
        a *= params.persistence
    return np.array(freqs, dtype=np.float64), np.array(amps, dtype=np.float64), norm


def fbm(points: np.ndarray, perm: np.ndarray, params: FractalParams) -> np.ndarray:
    """Fractional Brownian motion: sum a_i n_i / sum a_i, in [-1, 1]."""
    from .._native import noise as kernels

    pts = as_points(points)
    freqs, amps, norm = _octaves(params)
    out = np.empty(pts.shape[0], dtype=np.float64)
    kernels.fbm(pts, doubled(perm), freqs, amps, norm, out)
    return out


def hetero(points: np.ndarray, perm: np.ndarray, params: FractalParams) -> np.ndarray:
    """Heterogeneous multifractal: each octave weighted by the height so far.

    h_0 = n_0; h_i = h_{i-1} + a_i * w_i * n_i with w_i = clamp(h_{i-1} + offset', 0, 1)
    where offset' = offset - 1, so the default offset 1 puts the switch at
    sea level (h = 0): lowlands stay smooth, high ground turns jagged (the
    paper's section 4). Divided by sum a_i, in [-1, 1].
    """
    from .._native import noise as kernels

    pts = as_points(points)
    freqs, amps, norm = _octaves(params)
    out = np.empty(pts.shape[0], dtype=np.float64)
    kernels.hetero(pts, doubled(perm), freqs, amps, params.offset - 1.0, norm, out)
    return out


def ridged(points: np.ndarray, perm: np.ndarray, params: FractalParams) -> np.ndarray:
    """Musgrave's ridged multifractal.

    s_0 = (offset - |n_0|)^2; s_i = (offset - |n_i|)^2 * clamp(gain * s_{i-1}, 0, 1);
    r = sum a_i s_i. With offset >= 1 each s_i lies in [0, offset^2], so
    2 r / (offset^2 sum a_i) - 1 lies in [-1, 1]: ridges are the high values.
    """
    from .._native import noise as kernels

    pts = as_points(points)
    freqs, amps, norm = _octaves(params)
    bound = max(params.offset, abs(params.offset - 1.0)) ** 2
    out = np.empty(pts.shape[0], dtype=np.float64)
    kernels.ridged(pts, doubled(perm), freqs, amps, params.offset, params.gain, bound * norm, out)
    return out


FractalFn = Callable[[np.ndarray, np.ndarray, FractalParams], np.ndarray]

FRACTALS: dict[str, FractalFn] = {"fbm": fbm, "hetero": hetero, "ridged": ridged}


def fractal(kind: str, points: np.ndarray, perm: np.ndarray, params: FractalParams) -> np.ndarray:
    """Evaluate the fractal registered as ``kind``."""
    return FRACTALS[kind](np.asarray(points, dtype=np.float64), perm, params)
