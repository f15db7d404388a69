"""What every ground layer kind shares: the scatter rules and their placement."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pydantic import Field, field_validator

from . import World
from .schema import Float, Frozen, Int, Range, ordered_range

if TYPE_CHECKING:
    from ..assets.placement import SiteRules

from ..geometry.sphere_grid import MIN_SPACING  # the blue-noise grid's bound, no numpy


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
    clearance: Float = Field(
        0.02,
        ge=0,
        le=0.5,
        description="Least distance, in planet radii, from this layer's instances to those of "
        "the ground layers placed before it (vegetation in order, then rocks); 0: none",
    )
    clusters: Float | None = Field(
        None,
        ge=0.5,
        le=64,
        description="Gather the instances into patches: the frequency (cells per planet radius) "
        "of a noise density that replaces the even spread; None: even",
    )
    height: Range = Field(
        (0.02, 1.0), description="Band of height above sea level (terrain height units)"
    )
    max_slope: Float = Field(30.0, ge=0, le=90, description="Steepest ground, in degrees")
    latitude: Range = Field((0.0, 90.0), description="Band of |latitude|, in degrees")
    moisture: Range = Field((-1.0, 1.0), description="Band of the moisture noise (-1..1: any)")
    biomes: tuple[str, ...] | None = Field(
        None,
        min_length=1,
        max_length=66,
        description="Only on faces of these biomes (names of climate.biomes, rock, ocean); "
        "None: any. Needs a climate",
    )

    _h = field_validator("height")(classmethod(ordered_range(0, 2, "height")))
    _lat = field_validator("latitude")(classmethod(ordered_range(0, 90, "latitude")))
    _m = field_validator("moisture")(classmethod(ordered_range(-1, 1, "moisture")))

    def rules(self) -> SiteRules:
        """The placement's frozen SiteRules of this section."""
        from ..assets.placement import SiteRules

        return SiteRules(
            self.height,
            self.max_slope,
            self.latitude,
            self.moisture,
            self.density,
            self.count,
            self.clusters,
        )


def place_on_ground(
    layer: Scatter,
    name: str,
    prototypes: int,
    align: str,
    world: World,
    face_size: Any = None,
    face_group: Any = None,
) -> Any:
    """``assets.transforms.Instances`` of one ground layer on ``world.surface``.

    name: the layer's random stream name; align: "radial" (upright) or
    "normal" (on the face normal); sizes are the layer's, times the radius, times
    ``face_size`` (F,) of the face stood on if given; ``face_group`` (F,) int picks
    the prototype set by face (``placement.scatter``).
    """
    from ..assets.placement import InstanceRules, moisture_field, scatter
    from ..terrain.height import heights

    pose = InstanceRules(align=align, size=layer.size * world.radius)  # type: ignore[arg-type]
    face_ok = None
    if layer.biomes is not None and world.face_biome is not None:
        import numpy as np

        allowed = np.zeros(len(world.biome_names), bool)
        allowed[[world.biome_names.index(b) for b in layer.biomes]] = True
        face_ok = allowed[world.face_biome]
    return scatter(
        world.surface,
        lambda dirs: heights(dirs, world.terrain, world.seed),
        layer.rules(),
        pose,
        world.seed,
        name,
        spacing=layer.spacing,
        prototypes=prototypes,
        sea_level=world.terrain.sea_level,
        sea_radius=world.sea_radius,
        moisture_fn=lambda dirs: moisture_field(dirs, world.seed),
        level=world.level,
        face_ok=face_ok,
        avoid=world.water,
        taken=world.taken,
        clearance=layer.clearance * world.radius,
        face_size=face_size,
        face_group=face_group,
    )
