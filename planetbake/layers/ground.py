"""What every ground layer kind shares: the scatter rules and their placement."""

from __future__ import annotations

from typing import Any

from pydantic import Field, field_validator

from . import Ground
from .schema import Float, Frozen, Int, Range, ordered_range

# The least Poisson spacing the blue-noise grid allows (``assets.placement.MIN_SPACING``,
# derived there from the grid's cell bound). Stated here so that the preset model, built
# from the layers on every start, does not import the asset generators for a preset
# that places nothing; a test holds the two equal.
MIN_SPACING = 0.00864


class Scatter(Frozen):
    """Where a layer of ground assets may stand (Poisson-disk sites, then rules)."""

    variants: Int = Field(3, ge=1, le=16, description="Different meshes generated for the layer")
    size: Float = Field(0.03, gt=0, le=1, description="Instance height, in planet radii")
    spacing: Float = Field(
        0.05,
        ge=MIN_SPACING,
        lt=2,
        description="Least distance between sites on the unit sphere "
        f"(at least {MIN_SPACING}, the blue-noise grid's bound)",
    )
    count: Int | None = Field(
        None, ge=0, le=200000, description="At most this many instances (None: all that pass)"
    )
    density: Float = Field(1.0, ge=0, le=1, description="Probability of keeping a site that passes")
    height: Range = Field(
        (0.02, 1.0), description="Band of height above sea level (terrain height units)"
    )
    max_slope: Float = Field(30.0, ge=0, le=90, description="Steepest ground, in degrees")
    latitude: Range = Field((0.0, 90.0), description="Band of |latitude|, in degrees")
    moisture: Range = Field((-1.0, 1.0), description="Band of the moisture noise (-1..1: any)")

    _h = field_validator("height")(classmethod(ordered_range(0, 2, "height")))
    _lat = field_validator("latitude")(classmethod(ordered_range(0, 90, "latitude")))
    _m = field_validator("moisture")(classmethod(ordered_range(-1, 1, "moisture")))


def place_on_ground(
    preset: Any, layer: Scatter, name: str, prototypes: int, align: str, ground: Ground
) -> Any:
    """``assets.transforms.Instances`` of one ground layer on ``ground.surface``.

    name: the layer's random stream name; align: "radial" (upright) or
    "normal" (on the face normal); sizes are the layer's, times the radius.
    """
    from ..assets.placement import InstanceRules, moisture_field, scatter
    from ..terrain.height import heights, sea_altitude

    radius = preset.planet.radius
    pose = InstanceRules(align=align, size=layer.size * radius)  # type: ignore[arg-type]
    sea = sea_altitude(radius, preset.terrain) if preset.ocean.enabled else None
    return scatter(
        ground.surface,
        lambda dirs: heights(dirs, preset.terrain, preset.seed),
        layer,
        pose,
        preset.seed,
        name,
        spacing=layer.spacing,
        prototypes=prototypes,
        sea_level=preset.terrain.sea_level,
        sea_radius=sea,
        moisture_fn=lambda dirs: moisture_field(dirs, preset.seed),
        level=ground.level,
    )
