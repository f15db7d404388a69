"""Numba kernel behind ``terrain.palette``'s colour look-up; imported on first use.

Bit-identical to palette.lookup's numpy formula (np.clip, then np.interp per
channel), which serves small arrays and which the tests compare against:
numpy.interp's branches and operations in its order, compiled without
fastmath.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit

_OPTIONS = {"fastmath": False, "error_model": "numpy", "boundscheck": True}


@jit(**_OPTIONS)
def palette_rows(altitude, low, high, xs, ys, out):
    """out[i, c] = np.interp(clip((altitude[i] - low) / (high - low), 0, 1), xs, ys[:, c]).

    altitude (m,), xs (p,) nondecreasing with p >= 2, ys (p, 3), out (m, 3), all float64.
    """
    p = xs.shape[0]
    if p < 2:
        raise IndexError("the colour table needs two knots")
    span = high - low
    for i in range(altitude.shape[0]):
        t = (altitude[i] - low) / span
        if np.isnan(t):
            out[i, 0] = out[i, 1] = out[i, 2] = t
            continue
        t = t if t > 0.0 else 0.0  # numpy's clip: max, then min, NaN kept above
        t = t if t < 1.0 else 1.0
        if t > xs[p - 1]:
            j = p
        elif t < xs[0]:
            j = -1
        else:
            lo, hi = 0, p  # the first knot above t, less one
            while lo < hi:
                mid = lo + ((hi - lo) >> 1)
                if t >= xs[mid]:
                    lo = mid + 1
                else:
                    hi = mid
            j = lo - 1
        for c in range(3):
            if j == -1:
                v = ys[0, c]
            elif j == p:
                v = ys[p - 1, c]
            elif j == p - 1 or xs[j] == t:
                v = ys[j, c]
            else:
                y0, y1 = ys[j, c], ys[j + 1, c]
                slope = (y1 - y0) / (xs[j + 1] - xs[j])
                v = slope * (t - xs[j]) + y0
                if np.isnan(v):
                    v = slope * (t - xs[j + 1]) + y1
                    if np.isnan(v) and y0 == y1:
                        v = y0
            out[i, c] = v
