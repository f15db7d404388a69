"""Colours: the one parser of authored colours and the one sRGB transfer function.

Presets and the CLI author colours the way artists pick them: sRGB, as
``"#rrggbb"``, ``"#rgb"`` or a list of numbers in [0, 1]. Geometry and both
output formats carry linear RGB (glTF's COLOR_0 and baseColorFactor are
linear); textures and preview images are sRGB again (IEC 61966-2-1, both
directions here). numpy only, so the preset model, the palette, the asset
generators, the albedo baker and the preview can all use it without importing
one another. numpy is imported by the transfer functions, not at import: the preset
model parses colours on every start and must not load numpy for it.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Literal, overload

from .guarded import clip

if TYPE_CHECKING:
    import numpy as np

_HEX = re.compile(r"#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6})")
_HEX_ALPHA = re.compile(r"#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6}|[0-9a-fA-F]{8})")


@overload
def parse_color(value: object, *, alpha: Literal[False] = False) -> tuple[float, float, float]: ...
@overload
def parse_color(value: object, *, alpha: Literal[True]) -> tuple[float, float, float, float]: ...
def parse_color(value: object, *, alpha: bool = False) -> tuple[float, ...]:
    """An sRGB colour as floats in [0, 1]; raises ValueError with the reason.

    Accepts ``"#rrggbb"``, ``"#rgb"`` or ``[r, g, b]`` and returns (r, g, b).
    With ``alpha=True`` also ``"#rrggbbaa"``, ``[r, g, b, a]`` and
    ``"transparent"``, and returns (r, g, b, a), a = 1 where none is given.
    """
    if alpha:
        what = "'#rrggbb', '#rgb', '#rrggbbaa', 'transparent' or [r, g, b(, a)]"
    else:
        what = "'#rrggbb', '#rgb' or [r, g, b]"
    out: list[float]
    if isinstance(value, str):
        if alpha and value == "transparent":
            return (0.0, 0.0, 0.0, 0.0)
        if not (_HEX_ALPHA if alpha else _HEX).fullmatch(value):
            raise ValueError(f"colour {clip(value)} is not {what}")
        digits = value[1:]
        if len(digits) == 3:
            digits = "".join(c * 2 for c in digits)
        out = [int(digits[i : i + 2], 16) / 255.0 for i in range(0, len(digits), 2)]
    elif isinstance(value, (list, tuple)) and len(value) in ((3, 4) if alpha else (3,)):
        out = []
        for c in value:
            if isinstance(c, bool) or not isinstance(c, (int, float)):
                raise ValueError(f"colour component {clip(c)} is not a number")
            if not (0.0 <= float(c) <= 1.0):
                raise ValueError(f"colour component {clip(c)} is outside [0, 1]")
            out.append(float(c))
    else:
        raise ValueError(f"colour {clip(value)} is not {what}")
    if alpha and len(out) == 3:
        out.append(1.0)
    return tuple(out)


def srgb_to_linear(rgb: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """sRGB components in [0, 1] (any shape) to linear, float64."""
    import numpy as np

    from . import fmath

    c = np.asarray(rgb, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, fmath.power((c + 0.055) / 1.055, 2.4))


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """Linear components (any shape, clipped to [0, 1]) to sRGB in [0, 1], float64."""
    import numpy as np

    from . import fmath

    c = np.clip(linear, 0.0, 1.0).astype(np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * fmath.power(c, 1 / 2.4) - 0.055)


def linear_to_srgb8(linear: np.ndarray) -> np.ndarray:
    """Linear components (any shape, clipped to [0, 1]) to sRGB-encoded uint8, rounded."""
    import numpy as np

    return np.round(linear_to_srgb(linear) * 255.0).astype(np.uint8)
