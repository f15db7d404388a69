"""Fractal sums of improved Perlin noise: fBm and Musgrave's multifractals.

Every function takes points (n, 3) float64 and a ``FractalParams`` and returns
(n,) float64 in [-1, 1] (the range each docstring derives). Octave i samples
the noise at ``points * frequency * lacunarity**i`` with amplitude
``persistence**i``; the scale factors are built by repeated multiplication in
Python floats so that no libm ``pow`` enters the result.

Registry: ``FRACTALS[name]`` maps a preset's ``kind`` to its function.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .perlin import perlin3


@dataclass(frozen=True)
class FractalParams:
    """Parameters shared by the fractal sums (see ../shared/ASSETS.md).

    octaves: number of noise evaluations.
    frequency: lattice cells per unit of the input points at octave 0.
    lacunarity: frequency ratio between octaves (about 2).
    persistence: amplitude ratio between octaves (about 0.5).
    offset: hetero: height at which detail starts; ridged: ridge offset (about 1).
    gain: ridged only, how strongly one octave's ridges weight the next (about 2).
    """

    octaves: int = 6
    frequency: float = 1.0
    lacunarity: float = 2.0
    persistence: float = 0.5
    offset: float = 1.0
    gain: float = 2.0


def _octaves(params: FractalParams) -> list[tuple[float, float]]:
    """(frequency, amplitude) per octave."""
    out, f, a = [], params.frequency, 1.0
    for _ in range(params.octaves):
        out.append((f, a))
        f *= params.lacunarity
        a *= params.persistence
    return out


def fbm(points: np.ndarray, perm: np.ndarray, params: FractalParams) -> np.ndarray:
    """Fractional Brownian motion: sum a_i n_i / sum a_i, in [-1, 1]."""
    total = np.zeros(points.shape[0])
    norm = 0.0
    for f, a in _octaves(params):
        total += a * perlin3(points * f, perm)
        norm += a
    return np.clip(total / norm, -1.0, 1.0)


def hetero(points: np.ndarray, perm: np.ndarray, params: FractalParams) -> np.ndarray:
    """Heterogeneous multifractal: each octave weighted by the height so far.

    h_0 = n_0; h_i = h_{i-1} + a_i * w_i * n_i with w_i = clamp(h_{i-1} + offset', 0, 1)
    where offset' = offset - 1, so the default offset 1 puts the switch at
    sea level (h = 0): lowlands stay smooth, high ground turns jagged (the
    paper's section 4). Divided by sum a_i, in [-1, 1].
    """
    octs = _octaves(params)
    f0, _ = octs[0]
    h = perlin3(points * f0, perm)
    norm = 1.0
    shift = params.offset - 1.0
    for f, a in octs[1:]:
        w = np.clip(h + shift, 0.0, 1.0)
        h = h + a * w * perlin3(points * f, perm)
        norm += a
    return np.clip(h / norm, -1.0, 1.0)


def ridged(points: np.ndarray, perm: np.ndarray, params: FractalParams) -> np.ndarray:
    """Musgrave's ridged multifractal.

    s_0 = (offset - |n_0|)^2; s_i = (offset - |n_i|)^2 * clamp(gain * s_{i-1}, 0, 1);
    r = sum a_i s_i. With offset >= 1 each s_i lies in [0, offset^2], so
    2 r / (offset^2 sum a_i) - 1 lies in [-1, 1]: ridges are the high values.
    """
    octs = _octaves(params)
    bound = max(params.offset, abs(params.offset - 1.0)) ** 2
    result = np.zeros(points.shape[0])
    weight = np.ones(points.shape[0])
    norm = 0.0
    for i, (f, a) in enumerate(octs):
        signal = params.offset - np.abs(perlin3(points * f, perm))
        signal *= signal
        if i:
            signal *= weight
        weight = np.clip(signal * params.gain, 0.0, 1.0)
        result += a * signal
        norm += a
    return np.clip(2.0 * result / (bound * norm) - 1.0, -1.0, 1.0)


FractalFn = Callable[[np.ndarray, np.ndarray, FractalParams], np.ndarray]

FRACTALS: dict[str, FractalFn] = {"fbm": fbm, "hetero": hetero, "ridged": ridged}


def fractal(kind: str, points: np.ndarray, perm: np.ndarray, params: FractalParams) -> np.ndarray:
    """Evaluate the fractal registered as ``kind``."""
    return FRACTALS[kind](np.asarray(points, dtype=np.float64), perm, params)
