"""Colour parsing for presets and the sRGB to linear conversion.

Presets author colours the way artists pick them: sRGB, as ``"#rrggbb"``,
``"#rgb"`` or a list of three numbers in [0, 1]. Geometry and both output
formats carry linear RGB (glTF's COLOR_0 and baseColorFactor are linear).
"""

from __future__ import annotations

import re

import numpy as np

from ..guarded import clip

_HEX = re.compile(r"#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6})")


def parse_color(value: object) -> tuple[float, float, float]:
    """An sRGB colour as three floats in [0, 1]; raises ValueError with the reason."""
    if isinstance(value, str):
        if not _HEX.fullmatch(value):
            raise ValueError(f"colour {clip(value)} is not '#rrggbb', '#rgb' or [r, g, b]")
        digits = value[1:]
        if len(digits) == 3:
            digits = "".join(c * 2 for c in digits)
        return tuple(int(digits[i : i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]
    if isinstance(value, (list, tuple)) and len(value) == 3:
        out = []
        for c in value:
            if isinstance(c, bool) or not isinstance(c, (int, float)):
                raise ValueError(f"colour component {clip(c)} is not a number")
            if not (0.0 <= float(c) <= 1.0):
                raise ValueError(f"colour component {clip(c)} is outside [0, 1]")
            out.append(float(c))
        return tuple(out)  # type: ignore[return-value]
    raise ValueError(f"colour {clip(value)} is not '#rrggbb', '#rgb' or [r, g, b]")


def srgb_to_linear(rgb: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """sRGB components in [0, 1] (any shape) to linear, float64."""
    c = np.asarray(rgb, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
