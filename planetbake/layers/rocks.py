"""Rocks: one ground layer aligned to the surface normal."""

from __future__ import annotations

from pydantic import Field

from . import LayerKind, Placed, World, register
from .ground import MIN_SPACING, Scatter, place_on_ground
from .schema import Bool, Color, Float, MaterialName, Range


class RockLayer(Scatter):
    """Rocks, aligned to the surface normal."""

    enabled: Bool = True
    size: Float = Field(0.015, gt=0, le=1, description="Rock height, in planet radii")
    spacing: Float = Field(0.06, ge=MIN_SPACING, lt=2, description="Least distance between rocks")
    max_slope: Float = Field(60.0, ge=0, le=90, description="Steepest ground, in degrees")
    height: Range = Field((0.0, 2.0), description="Band of height above sea level")
    material: MaterialName = "rock"
    color: Color | None = Field(
        None, description="Rock colour (sRGB) of the prototypes' faces; None: the stock grey"
    )

    def params(self) -> object:
        """The rock generator's params with this layer's colour, or None (the stock rock)."""
        if self.color is None:
            return None
        from ..assets.rocks import RockParams
        from ..color import srgb_to_linear

        return RockParams(color=tuple(float(x) for x in srgb_to_linear(self.color)))  # type: ignore[arg-type]


def place(layer: RockLayer, index: int, world: World) -> Placed:
    """Rocks on the face normal, from the streams ``rocks``."""
    placed = place_on_ground(layer, "rocks", layer.variants, "normal", world)
    return Placed("rock", layer.variants, layer.material, placed, params=layer.params())


register(LayerKind("rocks", "ground", RockLayer, place, RockLayer))
