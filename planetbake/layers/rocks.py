"""Rocks: one ground layer aligned to the surface normal, coloured and sized by biome."""

from __future__ import annotations

from typing import Any

from pydantic import Field

from . import LayerKind, Placed, World, register
from .ground import MIN_SPACING, Scatter, place_on_ground
from .schema import Bool, Color, Float, Frozen, MaterialName, Range


class RockLook(Frozen):
    """How the rocks of one biome look (``rocks.by_biome``): unset keys keep the layer's."""

    color: Color | None = Field(None, description="Rock colour (sRGB) in this biome")
    size: Float | None = Field(
        None, gt=0, le=1, description="Rock height in this biome, planet radii"
    )


class RockLayer(Scatter):
    """Rocks, aligned to the surface normal."""

    enabled: Bool = True
    size: Float = Field(0.008, gt=0, le=1, description="Rock height, in planet radii")
    spacing: Float = Field(0.06, ge=MIN_SPACING, lt=2, description="Least distance between rocks")
    max_slope: Float = Field(60.0, ge=0, le=90, description="Steepest ground, in degrees")
    height: Range = Field((0.0, 2.0), description="Band of height above sea level")
    material: MaterialName = "rock"
    color: Color | None = Field(
        None, description="Rock colour (sRGB) of the prototypes' faces; None: the stock grey"
    )
    by_biome: dict[str, RockLook] | None = Field(
        None,
        max_length=66,
        description="Colour and size of the rocks standing in these biomes (names of "
        "climate.biomes, rock, ocean), each its own prototypes; needs a climate",
    )

    def params(self, color: tuple[float, float, float] | None = None) -> Any:
        """The rock generator's params with ``color`` (sRGB; default the layer's), or None
        (the stock rock)."""
        color = self.color if color is None else color
        if color is None:
            return None
        from ..assets.rocks import RockParams
        from ..color import srgb_to_linear

        return RockParams(color=tuple(float(x) for x in srgb_to_linear(color)))  # type: ignore[arg-type]


def place(layer: RockLayer, index: int, world: World) -> Placed | tuple[Placed, ...]:
    """Rocks on the face normal, from the streams ``rocks``.

    With ``by_biome`` (and a climate) the rocks standing in a listed biome take its
    size, and where it sets a colour are meshed as their own prototypes in it, named
    ``rock_<v>_<biome>``; every set draws from the one stream, so the sites are the
    same as without it.
    """
    looks = layer.by_biome or {}
    if not looks or world.face_biome is None:
        placed = place_on_ground(layer, "rocks", layer.variants, "normal", world)
        return Placed("rock", layer.variants, layer.material, placed, params=layer.params())
    import numpy as np

    from ..assets.transforms import Instances

    # One prototype set per colour: the layer's own (set 0), then each biome's that
    # sets one, in the order given; a look with a size alone keeps set 0's meshes.
    colours = [n for n in looks if looks[n].color is not None]
    group_of_biome = np.zeros(len(world.biome_names), np.int64)
    size_of_biome = np.ones(len(world.biome_names))
    for name, look in looks.items():
        b = world.biome_names.index(name)
        if look.color is not None:
            group_of_biome[b] = 1 + colours.index(name)
        if look.size is not None:
            size_of_biome[b] = look.size / layer.size
    faces = world.face_biome
    v = layer.variants
    inst = place_on_ground(
        layer, "rocks", v, "normal", world, size_of_biome[faces], group_of_biome[faces]
    )
    out = []
    for g in range(len(colours) + 1):
        sel = (inst.prototypes // v) == g
        if not sel.any():
            continue
        part = Instances(
            inst.positions[sel], inst.rotations[sel], inst.scales[sel], inst.prototypes[sel] - g * v
        )
        params = layer.params(looks[colours[g - 1]].color if g else None)
        tag = colours[g - 1] if g else ""
        out.append(Placed("rock", v, layer.material, part, params=params, tag=tag))
    return tuple(out)


register(LayerKind("rocks", "ground", RockLayer, place, RockLayer))
