"""The one sRGB decoding: authored (sRGB) colours to the linear RGB files hold.

numpy only, so the preset model, the palette and the asset generators can all
use it without importing one another.
"""

from __future__ import annotations

import numpy as np


def srgb_to_linear(rgb: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """sRGB components in [0, 1] (any shape) to linear, float64 (IEC 61966-2-1)."""
    c = np.asarray(rgb, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
