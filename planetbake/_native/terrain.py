"""The colour look-up kernel of ``kernels.c``, with terrain/_kernels.py's function and arguments."""

from __future__ import annotations

import numpy as np

from . import lib, threads
from ._arrays import address, check

# rows below which a second thread costs more than it saves
_ROWS_PER_THREAD = 1 << 16


def palette_rows(
    altitude: np.ndarray,
    low: float,
    high: float,
    xs: np.ndarray,
    ys: np.ndarray,
    out: np.ndarray,
) -> None:
    """out[i, c] = np.interp(clip((altitude[i] - low) / (high - low), 0, 1), xs, ys[:, c]);
    the rows split over the process's threads."""
    m, p = altitude.shape[0], xs.shape[0]
    status = lib().pb_palette_rows(
        address(altitude, np.float64, "altitude", (m,)),
        m,
        float(low),
        float(high),
        address(xs, np.float64, "xs", (p,)),
        address(ys, np.float64, "ys", (p, 3)),
        p,
        address(out, np.float64, "out", (m, 3), out=True),
        max(1, min(threads(), m // _ROWS_PER_THREAD)),
    )
    check(status, "palette")
