"""Terraced noise: an fBm stepped into flat treads and steep risers (mesas, buttes).

One fractal kind, registered in ``noise.fractal.FRACTALS`` as ``terraced`` (the
preset's terrain layer ``kind: terraced``, with ``steps``).
"""

from __future__ import annotations

import numpy as np

from .fractal import FRACTALS, FractalParams, fbm

# The share of each step taken by its riser: the rest of the step is a flat tread.
RISER = 0.3


def terraced(points: np.ndarray, perm: np.ndarray, params: FractalParams) -> np.ndarray:
    """Terraced fBm (n,) float64 in [-1, 1] at ``points`` (n, 3).

    u = (clamp(2 fbm, -1, 1) + 1) / 2 (an fBm's values gather near 0: doubled, they
    span the range); t = u * steps, k = floor(t), f = t - k; each step is flat until
    its last RISER share, which rises by a smoothstep s: h = 2 (k + s(f)) / steps - 1.
    ``params.steps`` terraces; no transcendental function, so every CPU agrees.
    """
    steps = float(params.steps)
    u = (np.clip(2.0 * fbm(points, perm, params), -1.0, 1.0) + 1.0) * 0.5
    t = u * steps
    k = np.minimum(np.floor(t), steps - 1.0)
    f = np.clip((t - k - (1.0 - RISER)) / RISER, 0.0, 1.0)
    rise = f * f * (3.0 - 2.0 * f)
    return 2.0 * (k + rise) / steps - 1.0


FRACTALS["terraced"] = terraced
