"""The viewer's text overlay: lines of the preview's bitmap font on a dark panel."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..preview.font import GLYPH_H, draw_text, text_mask

INK = (235, 235, 235, 255)
ERROR_INK = (255, 120, 110, 255)
PANEL = (0, 0, 0, 150)


@dataclass(frozen=True)
class FrameStats:
    """What the overlay reports of one frame: the planet's LOD (and whether it is
    pinned), its coverage of the viewport, faces and instances drawn, the
    instances per asset LOD, the frame time in milliseconds."""

    lod: int
    pinned: bool
    coverage: float
    faces: int
    instances: int
    asset_levels: tuple[int, ...]
    frame_ms: float

    def lines(self) -> list[str]:
        mode = "PINNED" if self.pinned else "AUTO"
        assets = " ".join(f"L{i}:{n:,}" for i, n in enumerate(self.asset_levels) if n)
        return [
            f"LOD {self.lod} ({mode})  COVERAGE {self.coverage:.3f}",
            f"FACES {self.faces:,}  INSTANCES {self.instances:,}",
            f"ASSETS {assets or '-'}",
            f"FRAME {self.frame_ms:.1f} MS",
        ]


def overlay_image(lines: list[str], errors: list[str], width: int, scale: int = 2) -> np.ndarray:
    """(h, w, 4) uint8 straight-alpha RGBA: ``lines`` then ``errors`` (in red), top
    left, on a translucent panel; w <= ``width`` (long lines are clipped)."""
    pad, gap = 3 * scale, 2 * scale
    rows = [(t, INK) for t in lines] + [(t, ERROR_INK) for t in errors]
    text_w = max((text_mask(t, scale).shape[1] for t, _ in rows), default=0)
    w = max(1, min(width, text_w + 2 * pad))
    h = len(rows) * (GLYPH_H * scale + gap) - gap + 2 * pad if rows else 1
    img = np.empty((h, w, 4), np.uint8)
    img[:] = PANEL
    for k, (text, ink) in enumerate(rows):
        img = draw_text(img, text, pad, pad + k * (GLYPH_H * scale + gap), ink, scale)
    return img


def composite(image: np.ndarray, over: np.ndarray, x: int = 0, y: int = 0) -> np.ndarray:
    """A copy of ``image`` (h, w, 3) uint8 with ``over`` (RGBA, straight alpha) blended at
    (x, y), clipped: what the window shows, for screenshots with the overlay."""
    out = image.copy()
    h = min(over.shape[0], out.shape[0] - y)
    w = min(over.shape[1], out.shape[1] - x)
    if h <= 0 or w <= 0:
        return out
    a = over[:h, :w, 3:4].astype(np.float32) / 255.0
    region = out[y : y + h, x : x + w, :3].astype(np.float32)
    mixed = region * (1.0 - a) + over[:h, :w, :3].astype(np.float32) * a
    out[y : y + h, x : x + w, :3] = np.round(mixed).astype(np.uint8)
    return out
