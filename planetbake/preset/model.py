"""The preset format: frozen pydantic models with documented defaults.

Every field's ``description`` is the documentation: ``planetbake schema``
turns it into a JSON Schema for editor completion. Units: lengths are in
planet radii unless a field says otherwise; colours are authored in sRGB.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import (
    Field,
    PrivateAttr,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from ..color import parse_color
from ..formats import MAP_KINDS, PROJECTIONS, TILE_STYLES, TILES_MAX_LEVEL
from ..formats import names as format_names
from ..formats import summary as format_summary
from ..layers import LAYERS
from ..layers import builtin as _builtin_layers  # noqa: F401  (registers the layer kinds)
from ..layers.schema import Bool, Choice, Color, Float, Int, MaterialName
from ..layers.schema import Frozen as _Frozen
from ..noise.fractal import FRACTALS

if TYPE_CHECKING:
    from ..layers.clouds import CloudLayer
    from ..layers.ring import RingLayer
    from ..layers.rocks import RockLayer
    from ..layers.vegetation import TreeLayer
    from ..targets import Target
    from ..terrain.climate import ClimateParams
    from ..terrain.erosion import ErosionParams
    from ..terrain.height import TerrainParams
    from ..terrain.palette import PaletteParams
    from ..terrain.water import RiverParams

Shading = Literal["flat", "smooth"]

MAX_SUBDIVISION = 14  # = geometry.icosphere.MAX_LEVEL


def _terrain_kinds() -> list[str]:
    return [*FRACTALS, "map"]  # "map" is terrain.height.MAP_KIND


class NoiseLayer(_Frozen):
    """One layer of the terrain height function: fractal noise, or a height map."""

    kind: Annotated[str, Choice(_terrain_kinds)] = Field(
        "ridged",
        description="A key of noise.fractal.FRACTALS, or map. fbm: plain fractal sum; hetero: "
        "Musgrave's heterogeneous multifractal (smooth lowlands, jagged highlands); "
        "ridged: Musgrave's ridged multifractal; terraced: an fBm stepped into flat terraces "
        "(mesas; steps); map: an equirect height map (path, range)",
    )
    path: str | None = Field(
        None,
        min_length=1,
        description="map: an equirect 8- or 16-bit greyscale PNG (a bake's maps/height.png), "
        "relative to the preset file",
    )
    range: tuple[Float, Float] = Field(
        (-1.0, 1.0),
        description="map: the heights (-1 deepest, 1 highest) of the map's 0 and its largest value",
    )
    weight: Float = Field(1.0, ge=-10, le=10, description="Weight of this layer in the sum")
    octaves: Int = Field(6, ge=1, le=16, description="Noise evaluations summed")
    frequency: Float = Field(1.5, gt=0, le=256, description="Noise cells per planet radius")
    lacunarity: Float = Field(2.0, ge=1, le=4, description="Frequency ratio between octaves")
    persistence: Float = Field(0.5, gt=0, le=1, description="Amplitude ratio between octaves")
    offset: Float = Field(
        1.0,
        ge=0,
        le=2,
        description="ridged: ridge offset; hetero: detail starts at height offset - 1",
    )
    gain: Float = Field(2.0, ge=0, le=8, description="ridged: feedback of one octave on the next")
    steps: Int | None = Field(
        None, ge=1, le=64, description="terraced: the number of terraces (default 6)"
    )

    @field_validator("range")
    @classmethod
    def _in_heights(cls, r: tuple[float, float]) -> tuple[float, float]:
        if not all(-1.0 <= v <= 1.0 for v in r):
            raise ValueError(f"range must lie within -1 .. 1, got {list(r)}")
        return r

    @model_validator(mode="after")
    def _map_has_a_path(self) -> NoiseLayer:
        if (self.kind == "map") != (self.path is not None):
            raise PydanticCustomError(
                "map_path",
                "a map layer needs a path, and only a map layer has one (kind {kind})",
                {"kind": self.kind},
            )
        return self


def _default_layers() -> tuple[NoiseLayer, ...]:
    return (
        NoiseLayer(kind="hetero", weight=0.7, frequency=1.2, octaves=7),
        NoiseLayer(kind="ridged", weight=0.3, frequency=2.0, octaves=5),
    )


class Terrain(_Frozen):
    """Displacement of the unit icosphere along its radial normal."""

    max_deformation: Float = Field(
        0.12,
        ge=0,
        le=0.9,
        description="Largest displacement, in planet radii (below 1, so the surface never reaches the centre)",
    )
    scale: Float = Field(2.0, ge=-16, le=16, description="Multiplies the summed noise")
    offset: Float = Field(-0.1, ge=-1, le=1, description="Added after scaling")
    sea_level: Float = Field(
        0.0, ge=-1, le=1, description="Sea level in height units (-1 deepest, 1 highest)"
    )
    layers: tuple[NoiseLayer, ...] = Field(
        default_factory=_default_layers, min_length=1, max_length=8
    )

    def params(self, images: dict[str, bytes] | None = None) -> TerrainParams:
        """The height function's frozen parameters (``terrain.height.TerrainParams``).

        images: path -> PNG bytes of the map layers' files (``Preset.textures``: the
        loader reads and checks them); a map layer whose file is not there is a
        ValueError."""
        from ..noise.fractal import FractalParams
        from ..terrain.height import HeightLayer, HeightMap, TerrainParams

        def source(n: NoiseLayer) -> FractalParams | HeightMap:
            if n.path is not None:
                from ..images import decode_gray

                data = (images or {}).get(n.path)
                if data is None:
                    raise ValueError(f"the map {n.path!r} was not read with the preset")
                pixels, depth = decode_gray(data)
                return HeightMap(pixels, (1 << depth) - 1, n.range[0], n.range[1])
            return FractalParams(
                octaves=n.octaves,
                frequency=n.frequency,
                lacunarity=n.lacunarity,
                persistence=n.persistence,
                offset=n.offset,
                gain=n.gain,
                steps=6 if n.steps is None else n.steps,
            )

        layers = tuple(HeightLayer(n.kind, n.weight, source(n)) for n in self.layers)
        return TerrainParams(layers, self.scale, self.offset, self.max_deformation, self.sea_level)


class Band(_Frozen):
    """One entry of the weighted colour look-up table."""

    color: Color
    weight: Float = Field(1.0, gt=0, le=1000, description="Share of the altitude range")


def _default_bands() -> tuple[Band, ...]:
    # Below sea level (height 0, the table's middle) the weights add up to 5,
    # above it to 5 too, so the beach starts at the shore.
    spec = [
        ("#0f2a5a", 2.5),
        ("#1f5fa0", 2.5),
        ("#e8d9a0", 0.4),
        ("#5fa040", 1.6),
        ("#3a7a30", 1.3),
        ("#7a6a58", 1.0),
        ("#f4f4f4", 0.7),
    ]
    return tuple(Band(color=parse_color(c), weight=w) for c, w in spec)


class Palette(_Frozen):
    """Weighted colour look-up table indexed by altitude, lowest band first."""

    bands: tuple[Band, ...] = Field(default_factory=_default_bands, min_length=1, max_length=64)
    blend: Float = Field(
        0.2, ge=0, le=1, description="0: hard band edges; 1: fully blended from band to band"
    )
    per_face: Bool = Field(
        True, description="One colour per triangle (low-poly look) instead of per corner"
    )
    range: tuple[Float, Float] = Field(
        (-0.8, 0.8),
        description="Heights (-1 deepest, 1 highest) at the bottom and top of the table",
    )

    @field_validator("range")
    @classmethod
    def _ordered(cls, r: tuple[float, float]) -> tuple[float, float]:
        if not -1.0 <= r[0] < r[1] <= 1.0:
            raise ValueError(f"range must satisfy -1 <= low < high <= 1, got {list(r)}")
        return r

    def params(self) -> PaletteParams:
        """The colour table's frozen parameters (``terrain.palette.PaletteParams``):
        the bands' colours in linear RGB."""
        import numpy as np

        from ..color import srgb_to_linear
        from ..terrain.palette import PaletteParams

        colors = srgb_to_linear(np.array([b.color for b in self.bands], dtype=np.float64))
        weights = np.array([b.weight for b in self.bands], dtype=np.float64)
        return PaletteParams(colors, weights, self.blend)


BiomeName = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]{0,31}$")]
RESERVED_BIOMES = ("rock", "ocean")  # the names after the table's (terrain.climate)
MAX_BIOMES = 64  # indices fit an unsigned byte with rock and ocean after them


def _bands(spec: list[tuple[str, float]]) -> tuple[Band, ...]:
    return tuple(Band(color=parse_color(c), weight=w) for c, w in spec)


class BiomeDecl(_Frozen):
    """One row of the biome table: a rectangle in (temperature, moisture) and its colours."""

    name: BiomeName = Field(description="Lower case, digits and '_' (not rock or ocean)")
    temperature: tuple[Float, Float] = Field(
        (-100.0, 100.0),
        description="Degrees C, [low, high); a high of 100 includes everything above",
    )
    moisture: tuple[Float, Float] = Field(
        (0.0, 1.0), description="0 dry .. 1 wet, [low, high); a high of 1 includes 1"
    )
    bands: tuple[Band, ...] = Field(
        min_length=1,
        max_length=64,
        description="Colour bands by altitude, from the sea to the top of palette.range",
    )

    @field_validator("temperature")
    @classmethod
    def _t(cls, r: tuple[float, float]) -> tuple[float, float]:
        if not -100.0 <= r[0] < r[1] <= 100.0:
            raise ValueError(f"temperature must satisfy -100 <= low < high <= 100, got {list(r)}")
        return r

    @field_validator("moisture")
    @classmethod
    def _m(cls, r: tuple[float, float]) -> tuple[float, float]:
        if not 0.0 <= r[0] < r[1] <= 1.0:
            raise ValueError(f"moisture must satisfy 0 <= low < high <= 1, got {list(r)}")
        return r


def _default_biomes() -> tuple[BiomeDecl, ...]:
    # First match wins (terrain.climate.classify); after ASSETS.md's Whittaker
    # diagram, in degrees C of the annual mean and a 0..1 moisture index.
    snow = ("#f4f4f4", 0.7)
    stone = ("#7b6b59", 1.0)
    rows = [
        ("ice", (-100, -15), (0, 1), [("#dce8f0", 1.0), ("#f7fbff", 1.0)]),
        ("tundra", (-15, -7), (0, 1), [("#8a8c6a", 1.5), ("#a59f86", 1.0), ("#e8ecef", 0.8)]),
        ("taiga", (-7, 3), (0.2, 1), [("#3f6b3a", 1.5), ("#2e5132", 1.5), stone, snow]),
        ("desert", (3, 100), (0, 0.18), [("#e8cf8e", 1.5), ("#d7a866", 1.5), ("#b27a4b", 1.0)]),
        ("rainforest", (16, 100), (0.6, 1), [("#e6d59b", 0.3), ("#1f7a35", 2.0), ("#166128", 1.5), stone, snow]),
        ("savanna", (16, 100), (0, 1), [("#e6d59b", 0.3), ("#c2b25a", 1.5), ("#9e9a4a", 1.5), stone, snow]),
        ("temperate_forest", (-7, 16), (0.4, 1), [("#e6d59b", 0.2), ("#4f8f3a", 1.5), ("#3a7a30", 1.5), stone, snow]),
        ("grassland", (-7, 16), (0, 1), [("#e6d59b", 0.2), ("#8fb552", 1.5), ("#6f9a45", 1.5), stone, snow]),
    ]  # fmt: skip
    return tuple(
        BiomeDecl(name=n, temperature=t, moisture=m, bands=_bands(b)) for n, t, m, b in rows
    )


def _default_rock() -> tuple[Band, ...]:
    return _bands([("#7d7468", 1.0), ("#9a948c", 1.0)])


class Climate(_Frozen):
    """Temperature and moisture over the planet, and the biomes they make (off unless set)."""

    enabled: Bool = True
    equator: Float = Field(
        28.0, ge=-100, le=100, description="Sea-level temperature at the equator, degrees C"
    )
    pole: Float = Field(
        -20.0, ge=-100, le=100, description="Sea-level temperature at the poles, degrees C"
    )
    lapse: Float = Field(
        40.0,
        ge=0,
        le=1000,
        description="Degrees lost per height unit above the sea (6.5 K/km with height 1 "
        "at about 6 km)",
    )
    temperature_noise: Float = Field(
        12.0,
        ge=0,
        le=400,
        description="Degrees per unit of the temperature noise (an fBm mostly within +-0.25)",
    )
    reach: Float = Field(
        0.06, gt=0, le=10, description="Planet radii over which the ocean's moisture falls to 1/e"
    )
    moisture_noise: Float = Field(0.5, ge=0, le=1, description="Share of moisture from a noise")
    wind: Float = Field(
        0.0,
        ge=0,
        le=100,
        description="Rain shadow: extra cost of carrying moisture against the prevailing wind "
        "(easterlies below 30 degrees and above 60, westerlies between); 0 off",
    )
    uphill: Float = Field(
        0.0, ge=0, le=1000, description="Rain shadow: extra cost per height unit climbed"
    )
    rock_slope: Float = Field(
        40.0, ge=0, le=90, description="Faces steeper than this (degrees) read as rock"
    )
    rock: tuple[Band, ...] = Field(
        default_factory=_default_rock,
        min_length=1,
        max_length=64,
        description="The rock's colour bands by altitude",
    )
    fade: tuple[Float, Float] = Field(
        (6.0, 0.12),
        description="Degrees and moisture over which a biome border fades at palette.blend 1",
    )
    biomes: tuple[BiomeDecl, ...] = Field(
        default_factory=_default_biomes,
        min_length=1,
        max_length=MAX_BIOMES,
        description="The biome table, first match first; the last takes what no row holds",
    )

    @field_validator("fade")
    @classmethod
    def _fade(cls, f: tuple[float, float]) -> tuple[float, float]:
        if not (0 <= f[0] <= 100 and 0 <= f[1] <= 1):
            raise ValueError(f"fade must be [0..100 degrees, 0..1 moisture], got {list(f)}")
        return f

    @field_validator("biomes")
    @classmethod
    def _names(cls, rows: tuple[BiomeDecl, ...]) -> tuple[BiomeDecl, ...]:
        seen: set[str] = set()
        for row in rows:
            if row.name in RESERVED_BIOMES:
                raise ValueError(f"{row.name!r} is the name of a built-in biome (rock, ocean)")
            if row.name in seen:
                raise ValueError(f"biome {row.name!r} is named twice")
            seen.add(row.name)
        return rows

    def params(self, blend: float) -> ClimateParams:
        """The climate's frozen parameters (``terrain.climate.ClimateParams``), the band
        tables in linear RGB with the palette's ``blend``."""
        import numpy as np

        from ..color import srgb_to_linear
        from ..terrain.climate import Biome, ClimateParams
        from ..terrain.palette import PaletteParams

        def table(bands: tuple[Band, ...]) -> PaletteParams:
            colors = srgb_to_linear(np.array([b.color for b in bands], dtype=np.float64))
            return PaletteParams(colors, np.array([b.weight for b in bands], np.float64), blend)

        inf = float("inf")
        rows = tuple(
            Biome(
                b.name,
                (b.temperature[0] if b.temperature[0] > -100 else -inf,
                 b.temperature[1] if b.temperature[1] < 100 else inf),
                (b.moisture[0], b.moisture[1] if b.moisture[1] < 1 else inf),
                table(b.bands),
            )
            for b in self.biomes
        )  # fmt: skip
        return ClimateParams(
            rows,
            table(self.rock),
            self.equator,
            self.pole,
            self.lapse,
            self.temperature_noise,
            self.reach,
            self.moisture_noise,
            self.wind,
            self.uphill,
            self.rock_slope,
            self.fade,
        )

    @property
    def names(self) -> tuple[str, ...]:
        """Every biome's name: the table's, then rock and ocean."""
        return (*(b.name for b in self.biomes), *RESERVED_BIOMES)


class Erosion(_Frozen):
    """Stream-power and thermal erosion of the finest level (off unless set)."""

    enabled: Bool = True
    steps: Int = Field(
        8, ge=0, le=64, description="Stream-power steps, each after a fresh flood (at most 64)"
    )
    strength: Float = Field(
        0.05,
        ge=0,
        le=10,
        description="K dt of the stream-power law per step, with the drainage area a share of "
        "the planet's surface and lengths in planet radii (finer LODs cut deeper channels)",
    )
    area_exponent: Float = Field(0.5, ge=0.1, le=1, description="m of dh/dt = -K A^m S")
    talus: Float = Field(
        33.0, ge=1, le=89, description="Thermal erosion's talus angle, degrees of slope"
    )
    thermal_rate: Float = Field(
        0.5, ge=0, le=1, description="Share of half the steepest excess moved per sweep"
    )
    sweeps: Int = Field(4, ge=0, le=64, description="Thermal erosion sweeps (at most 64)")

    def params(self) -> ErosionParams:
        """The erosion's frozen parameters (``terrain.erosion.ErosionParams``)."""
        from ..terrain.erosion import ErosionParams

        return ErosionParams(
            self.steps,
            self.strength,
            self.area_exponent,
            self.talus,
            self.thermal_rate,
            self.sweeps,
        )


class Rivers(_Frozen):
    """Depressions filled, lakes, rivers (off unless set)."""

    enabled: Bool = True
    threshold: Float = Field(
        0.0005,
        gt=0,
        le=1,
        description="Share of the planet's surface (times the climate's moisture) that must "
        "drain through a vertex for a river to run there",
    )
    width: Float = Field(
        0.003, gt=0, le=0.1, description="A river's width at the threshold, planet radii"
    )
    max_width: Float = Field(0.012, gt=0, le=0.2, description="The widest river, planet radii")
    lift: Float = Field(
        0.0005, ge=0, le=0.05, description="How far ribbons stand above the ground, planet radii"
    )
    carve: Float = Field(
        0.0,
        ge=0,
        le=0.05,
        description="Depth rivers carve into the finest level at the threshold, planet radii "
        "(growing with the square root of the area, at most 4 times this); 0 none",
    )
    lakes: Bool = Field(True, description="Depressions hold lakes (else they are filled)")
    min_lake: Float = Field(
        1e-3, ge=0, le=1, description="Smaller depressions (share of the surface) are filled"
    )
    material: MaterialName = Field(
        "river", description="The rivers' material (built-in: an instance of ocean)"
    )
    lake_material: MaterialName = Field(
        "lake", description="The lakes' material (built-in: an instance of ocean)"
    )

    @model_validator(mode="after")
    def _widths(self) -> Rivers:
        if self.max_width < self.width:
            raise ValueError(f"max_width {self.max_width} is below width {self.width}")
        return self

    def params(self) -> RiverParams:
        """The rivers' frozen parameters (``terrain.water.RiverParams``)."""
        from ..terrain.water import RiverParams

        return RiverParams(
            self.threshold, self.width, self.max_width, self.lift, self.carve, self.lakes,
            self.min_lake,
        )  # fmt: skip


class Planet(_Frozen):
    """The planet body and its level-of-detail chain."""

    # Below a thousandth the instances' sizes lose their footing: the smallest
    # (0.002 of a rock's 0.015 radii) meets the absolute tolerances of placement
    # and check, and at about 1e-320 a size is 0 (an internal error before).
    radius: Float = Field(
        1.0, ge=1e-3, le=1e6, description="Radius at height 0, in scene units (0.001 to 1e6)"
    )
    lods: tuple[Int, ...] = Field(
        (6, 5, 4, 3),
        min_length=1,
        max_length=8,
        description="Subdivision level per LOD, LOD0 (most detailed) first, strictly decreasing",
    )
    shading: Shading = Field("flat", description="flat: a normal per face; smooth: shared vertices")

    @field_validator("lods")
    @classmethod
    def _decreasing(cls, lods: tuple[int, ...]) -> tuple[int, ...]:
        for n in lods:
            if not 0 <= n <= MAX_SUBDIVISION:
                raise ValueError(f"subdivision level {n} is outside 0..{MAX_SUBDIVISION}")
        if any(a <= b for a, b in zip(lods, lods[1:], strict=False)):
            raise ValueError(f"levels must be strictly decreasing, got {list(lods)}")
        return lods


class Ocean(_Frozen):
    """An optional sphere at sea level with its own translucent material."""

    enabled: Bool = True
    level: Int = Field(5, ge=0, le=9, description="Subdivision level of the ocean sphere")
    shading: Shading = "smooth"


class PhongMaterial(_Frozen):
    """Phong-style parameters (the paper's section 2), every one set."""

    diffuse: Color = Field((1.0, 1.0, 1.0), description="Diffuse colour (times vertex colour)")
    ambient: Color = Field((0.0, 0.0, 0.0), description="Ambient colour (kept in extras)")
    specular: Color = Field((0.1, 0.1, 0.1), description="Specular colour")
    shininess: Float = Field(16.0, ge=0, le=10000, description="Phong specular power n")
    emissive: Color = Field((0.0, 0.0, 0.0), description="Emissive colour")
    emissive_strength: Float = Field(1.0, ge=0, le=1000, description="Multiplies emissive")
    opacity: Float = Field(1.0, ge=0, le=1, description="1 opaque; below 1 alpha-blended")
    texture: str | None = Field(
        None, description="PNG or JPEG, relative to the preset file (multiplies diffuse)"
    )


PHONG_FIELDS = tuple(PhongMaterial.model_fields)

# The built-in materials every preset can use without declaring them. The asset
# generators colour their meshes per vertex, so the asset materials' diffuse is
# white (it multiplies those colours); declare one to tint a whole layer.
BUILTIN_MATERIALS: dict[str, PhongMaterial] = {
    "terrain": PhongMaterial(specular=(0.1, 0.1, 0.1), shininess=16.0),
    "ocean": PhongMaterial(
        diffuse=(0.12, 0.35, 0.65), specular=(0.6, 0.6, 0.6), shininess=120.0, opacity=0.7
    ),
    "foliage": PhongMaterial(specular=(0.06, 0.06, 0.06), shininess=8),
    "bark": PhongMaterial(specular=(0.03, 0.03, 0.03), shininess=4),
    "rock": PhongMaterial(specular=(0.12, 0.12, 0.12), shininess=10),
    "cloud": PhongMaterial(
        diffuse=(1.0, 1.0, 1.0), specular=(0.0, 0.0, 0.0), shininess=2, opacity=0.85
    ),  # fmt: skip
    "ring": PhongMaterial(specular=(0.1, 0.1, 0.1), shininess=6),
}


class MaterialDecl(_Frozen):
    """A material a preset declares: a base material, or an instance of ``base``.

    Only the keys given are set; the rest come from ``base`` (an instance), from
    the built-in of the same name, or from the PhongMaterial defaults.
    """

    base: MaterialName | None = Field(None, description="Make this an instance of that material")
    diffuse: Color | None = None
    ambient: Color | None = None
    specular: Color | None = None
    shininess: Float | None = Field(None, ge=0, le=10000)
    emissive: Color | None = None
    emissive_strength: Float | None = Field(None, ge=0, le=1000)
    opacity: Float | None = Field(None, ge=0, le=1)
    texture: str | None = Field(None, min_length=1, description="PNG or JPEG, relative path")

    def overrides(self) -> dict:
        """The Phong keys this declaration sets, with their values."""
        return {k: getattr(self, k) for k in PHONG_FIELDS if getattr(self, k) is not None}


# Built-in material instances: declared by planetbake, not the preset. A preset that
# declares one of these names changes the keys it gives; its base stays unless set.
BUILTIN_INSTANCES: dict[str, str] = {"river": "ocean", "lake": "ocean"}


def material_decls(materials: dict[str, MaterialDecl]) -> dict[str, MaterialDecl]:
    """A preset's declarations with the built-in instances (BUILTIN_INSTANCES) added."""
    out = dict(materials)
    for name, base in BUILTIN_INSTANCES.items():
        decl = out.get(name)
        if decl is None:
            out[name] = MaterialDecl(base=base)
        elif decl.base is None:
            out[name] = decl.model_copy(update={"base": base})
    return out


class Assign(_Frozen):
    """Which material (or instance) each generated mesh uses."""

    terrain: MaterialName = "terrain"
    ocean: MaterialName = "ocean"


class Albedo(_Frozen):
    """Optional albedo bake: one planet LOD UV-unwrapped (xatlas), its colours in a texture."""

    enabled: Bool = False
    lod: Int = Field(1, ge=0, le=7, description="Which LOD of planet.lods (0 = most detailed)")
    size: Int = Field(512, ge=16, le=8192, description="Texture width and height in pixels")


class Maps(_Frozen):
    """Maps of the surface (``maps/<kind>.png``, or ``maps/<kind>_<face>.png`` for a
    cube), sampled from the height function at every pixel's direction."""

    kinds: tuple[Annotated[str, Choice(lambda: MAP_KINDS)], ...] = Field(
        ("height", "normal", "color"),
        min_length=1,
        max_length=len(MAP_KINDS),
        description="; ".join(f"{k.name}: {k.summary}" for k in MAP_KINDS.values()),
    )
    projection: Annotated[str, Choice(lambda: PROJECTIONS)] = Field(
        "equirect",
        description="; ".join(f"{p.name}: {p.summary}" for p in PROJECTIONS.values()),
    )
    size: Int = Field(
        2048,
        ge=8,
        le=max(p.max_size for p in PROJECTIONS.values()),
        description="Width in pixels: equirect (even, up to 16384) is size x size/2, "
        "each cube face size x size (up to 4096)",
    )

    @field_validator("kinds")
    @classmethod
    def _once(cls, kinds: tuple[str, ...]) -> tuple[str, ...]:
        twice = sorted({k for k in kinds if kinds.count(k) > 1})
        if twice:
            raise ValueError(f"kinds are listed once each; twice: {', '.join(twice)}")
        return kinds

    @field_validator("size")
    @classmethod
    def _fits(cls, size: int, info: ValidationInfo) -> int:
        projection = PROJECTIONS.get(info.data.get("projection", ""))
        if projection is None:
            return size
        if size > projection.max_size:
            raise ValueError(
                f"{projection.name} maps are at most {projection.max_size} pixels wide, got {size}"
            )
        if size % projection.aspect:
            raise ValueError(
                f"{projection.name} maps are an even number of pixels wide, got {size}"
            )
        return size


class Tiles(_Frozen):
    """Hex tiles for game logic (tiles.json, tiles.glb): the Goldberg dual of the
    level-n icosphere, 10 * 4^n + 2 tiles, 12 of them pentagons."""

    level: Int = Field(
        4,
        ge=0,
        le=TILES_MAX_LEVEL,
        description=f"Icosphere level n (0..{TILES_MAX_LEVEL}): 10 * 4^n + 2 tiles",
    )
    style: Literal["flat", "thick"] = Field(
        "flat", description="; ".join(f"{k}: {v}" for k, v in TILE_STYLES.items())
    )


def _target_names() -> list[str]:
    from ..targets import names

    return names()


class Output(_Frozen):
    """What files a bake writes, for which engine (``planetbake targets``).

    ``target`` decides everything left unset here (None: the target's choice);
    a setting the target's engine cannot load is refused at its line.
    """

    target: Annotated[str, Choice(_target_names)] = Field(
        "generic",
        description="Bake target (engine profile): generic, web, unity, unreal, godot, "
        "blender; `planetbake targets` lists what each decides",
    )
    formats: tuple[Annotated[str, Choice(format_names)], ...] | None = Field(
        None,
        min_length=1,
        description=f"{format_summary()} [default: the target's]",
    )
    lod_files: Bool | None = Field(
        None,
        description="glTF formats: also write planet_LOD<i> files, one per LOD "
        "[default: the target's]",
    )
    instancing: Literal["gpu", "nodes"] | None = Field(
        None,
        description="glTF instances: gpu (EXT_mesh_gpu_instancing) or nodes (one plain node "
        "each, for engines without the extension) [default: the target's]",
    )
    compress: Literal["none", "meshopt"] | None = Field(
        None,
        description="glTF compression: none or meshopt (EXT_meshopt_compression, required "
        "by the file) [default: the target's]",
    )
    quantize: Bool | None = Field(
        None,
        description="glTF quantisation of positions, normals and instance transforms "
        "(KHR_mesh_quantization, required by the file) [default: the target's]",
    )
    asset_lods: tuple[Float, ...] = Field(
        (1.0, 0.5, 0.25),
        min_length=1,
        max_length=6,
        description="Face ratio of each asset LOD (assets/<kind>_<variant> files)",
    )
    colliders: Bool = Field(
        True,
        description="Collision proxies of the planet and of every asset prototype, named "
        "and placed as the target says (colliders/<owner>.glb, Godot's -colonly nodes, "
        "Unreal's UCX_ pieces)",
    )
    collider_faces: Int = Field(
        20480,
        ge=20,
        le=20 * 4**10,
        description="Face budget of the planet's collision proxy: the finest icosphere "
        "level within it (20 * 4^n faces), at most the planet's LOD0",
    )
    maps: Maps | None = Field(
        None,
        description="Height, normal and colour maps of the surface (maps/); off when absent",
    )
    tiles: Tiles | None = Field(
        None,
        description="Hex tiles with adjacency (tiles.json, tiles.glb); off when absent",
    )

    def resolved(self) -> Target:
        """The target's record with this section's settings applied; raises ValueError
        with the reason for a combination the target's engine cannot load."""
        from ..targets import resolve

        return resolve(
            self.target,
            formats=self.formats,
            lod_files=self.lod_files,
            instancing=self.instancing,
            compression=self.compress,
            quantize=self.quantize,
        )

    @model_validator(mode="after")
    def _loadable(self) -> Output:
        try:
            self.resolved()
        except ValueError as exc:
            raise PydanticCustomError("target", "{reason}", {"reason": str(exc)}) from None
        return self


class PresetCore(_Frozen):
    """The sections of a preset before its decoration layers (see ``preset_model``)."""

    name: str = Field(
        "default",
        pattern=r"^[a-z0-9][a-z0-9_-]{0,63}$",
        description="Output folder name; lower case, digits, '-' and '_'",
    )
    description: str = Field("", max_length=500)
    seed: Int = Field(1, ge=0, le=2**63 - 1, description="Seed of every random stream")
    planet: Planet = Field(default_factory=Planet)
    terrain: Terrain = Field(default_factory=Terrain)
    palette: Palette = Field(default_factory=Palette)
    ocean: Ocean = Field(default_factory=Ocean)
    materials: dict[MaterialName, MaterialDecl] = Field(
        default_factory=dict,
        description="Materials and instances by name; built-ins: " + ", ".join(BUILTIN_MATERIALS),
    )
    assign: Assign = Field(default_factory=Assign)
    climate: Climate | None = Field(
        None, description="Temperature, moisture and biomes; off unless set (`climate: {}`)"
    )
    erosion: Erosion | None = Field(
        None, description="Stream-power and thermal erosion; off unless set (`erosion: {}`)"
    )
    rivers: Rivers | None = Field(
        None, description="Lakes and rivers; off unless set (`rivers: {}`)"
    )
    albedo: Albedo = Field(default_factory=Albedo)

    _source_dir: Path | None = PrivateAttr(default=None)
    _textures: dict[str, bytes] = PrivateAttr(default_factory=dict)

    @property
    def source_dir(self) -> Path | None:
        """The folder of the preset file (textures are relative to it), if loaded from one."""
        return self._source_dir

    @property
    def textures(self) -> dict[str, bytes]:
        """Texture path as written -> the file's bytes, read and decoded once at load time."""
        return dict(self._textures)

    @model_validator(mode="after")
    def _references(self) -> PresetCore:
        for path, message in material_reference_problems(self):
            raise PydanticCustomError("reference", message, {"path": path})
        return self

    @property
    def target(self) -> Target:
        """The resolved bake target (``output.target`` with the section's settings)."""
        output: Output = getattr(self, "output")  # noqa: B009  (added by preset_model)
        return output.resolved()

    def section(self, key: str) -> Any:
        """The ``climate``, ``erosion`` or ``rivers`` section (OPTIONAL_KEYS) when set and
        enabled, else None."""
        value = getattr(self, key)
        return value if value is not None and value.enabled else None

    def canonical(self) -> dict:
        """The preset as plain JSON data (every default filled in). ``output.maps`` is
        left out while it is off (absent), and a noise layer's map keys (``path``,
        ``range``): a preset written before the maps existed keeps its canonical
        form, and so its digests, catalogue keys and the bytes of its files. So are the
        sections that are off unless set (OPTIONAL_KEYS) and a layer's unset keys
        (UNSET_LAYER_KEYS: ``biomes``, ``clusters``, colours)."""
        data = self.model_dump(mode="json")
        output = data.get("output")
        for key in ("maps", "tiles"):
            if isinstance(output, dict) and output.get(key) is None:
                output.pop(key, None)
        for layer in data["terrain"]["layers"]:
            if layer.get("path") is None:  # a noise layer: the map keys mean nothing
                layer.pop("path", None)
                layer.pop("range", None)
            if layer.get("steps", 0) is None:  # not a terraced layer's: as before it existed
                del layer["steps"]
        for key in OPTIONAL_KEYS:
            if data.get(key) is None:
                data.pop(key, None)
        for kind in LAYERS.values():
            items = data.get(kind.key)
            for item in items if isinstance(items, list) else [items]:
                for key in UNSET_LAYER_KEYS:
                    if isinstance(item, dict) and key in item and item[key] is None:
                        del item[key]
        return data


OPTIONAL_KEYS = ("climate", "erosion", "rivers")
# A layer's keys that mean "not used" when None, left out of the canonical form then.
UNSET_LAYER_KEYS = ("biomes", "clusters", "color", "foliage", "bark", "by_biome")


def preset_model() -> type[PresetCore]:
    """The Preset model: PresetCore, a key per registered layer kind (registry
    order), then ``output``. Built once at import as ``Preset``; call it again
    after registering a layer kind in-process (tests, plug-ins)."""
    fields: dict[str, Any] = {}
    for kind in LAYERS.values():
        if kind.many:
            ann: Any = tuple[kind.section, ...]  # type: ignore[name-defined]
            spec = Field(
                default_factory=kind.default,
                max_length=kind.max_items,
                description=kind.description or None,
            )
        else:
            ann = kind.section
            spec = Field(default_factory=kind.default, description=kind.description or None)
        fields[kind.key] = (ann, spec)
    fields["output"] = (Output, Field(default_factory=Output))
    model = create_model("Preset", __base__=PresetCore, __module__=__name__, **fields)
    model.__doc__ = "A complete, validated bake description."
    return model


if TYPE_CHECKING:
    # For type checkers only (they cannot see a model built at run time); a test
    # holds these names to the registry.
    class Preset(PresetCore):
        # Every key has a default (the registry's factory): Preset() is the default preset.
        vegetation: tuple[TreeLayer, ...] = Field(default_factory=tuple)
        rocks: RockLayer = Field(default_factory=RockLayer)
        clouds: CloudLayer = Field(default_factory=CloudLayer)
        ring: RingLayer = Field(default_factory=RingLayer)
        output: Output = Field(default_factory=Output)

else:
    Preset = preset_model()


MAX_INSTANCE_DEPTH = 32  # instances of instances; deeper chains are refused at their line


def instance_chain(materials: dict[str, MaterialDecl], name: str) -> list[str]:
    """``name`` and the bases it derives from, nearest first, ending at a non-instance.

    Iterative; assumes the references were checked (no cycle, depth bounded).
    """
    chain = [name]
    decl = materials.get(name)
    while decl is not None and decl.base is not None:
        chain.append(decl.base)
        decl = materials.get(decl.base)
    return chain


def _chain_problems(materials: dict[str, MaterialDecl], unknown) -> list[tuple[tuple, str]]:
    """(key path, message) for unknown bases, cycles and over-deep chains, in declaration order.

    Linear in the number of declarations: each material's depth (instance hops
    to a non-instance) is found once, walking iteratively and memoising.
    """
    known = set(BUILTIN_MATERIALS) | set(materials)
    depth: dict[str, int] = {}  # resolved: hops below a non-instance
    loops: dict[str, str] = {}  # in or leading into a cycle: the cycle, as text
    for start in materials:
        path: list[str] = []
        on_path: dict[str, int] = {}
        cur: str | None = start
        while cur is not None and cur not in depth and cur not in loops:
            decl = materials.get(cur)
            if decl is None or decl.base is None or decl.base not in known:
                depth[cur] = 0
                break
            if cur in on_path:
                cycle = [*path[on_path[cur] :], cur]
                loop = " -> ".join(cycle)
                if len(cycle) > 8:
                    loop = " -> ".join([*cycle[:3], f"... ({len(cycle) - 4} more)", *cycle[-1:]])
                loops.update(dict.fromkeys(path, loop))
                break
            on_path[cur] = len(path)
            path.append(cur)
            cur = decl.base
        if cur is not None and cur in loops:
            loops.update({n: loops[cur] for n in path if n not in loops})
        else:
            base = depth.get(cur, 0) if cur is not None else 0
            for n in reversed(path):
                if n != cur:
                    base += 1
                    depth[n] = base
    problems: list[tuple[tuple, str]] = []
    for name, decl in materials.items():
        if decl.base is None:
            continue
        where = ("materials", name, "base")
        if decl.base not in known:
            problems.append((where, unknown(decl.base)))
        elif name in loops:
            problems.append((where, f"instances form a cycle: {loops[name]}"))
        elif depth[name] > MAX_INSTANCE_DEPTH:
            problems.append(
                (
                    where,
                    f"an instance chain {depth[name]:,} materials deep, over "
                    f"the limit of {MAX_INSTANCE_DEPTH}",
                )
            )
    return problems


def _biome_problems(preset: PresetCore) -> list[tuple[tuple, str]]:
    """(key path, message) for a layer's ``biomes`` or ``by_biome`` naming no biome of
    the climate."""
    climate = preset.section("climate")
    names = set(climate.names) if climate is not None else set()
    problems: list[tuple[tuple, str]] = []
    for kind in LAYERS.values():
        items = getattr(preset, kind.key)
        for i, s in enumerate(items if kind.many else (items,)):
            where = (kind.key, i, "biomes") if kind.many else (kind.key, "biomes")
            for j, name in enumerate(getattr(s, "biomes", None) or ()):
                if climate is None:
                    problems.append((where, "biomes need a climate (`climate:` in the preset)"))
                    break
                if name not in names:
                    known = ", ".join(sorted(names))
                    problems.append(((*where, j), f"unknown biome {name!r}; known: {known}"))
            looks = getattr(s, "by_biome", None) or {}
            at = where[:-1] + ("by_biome",)
            for name in looks:
                if climate is None:
                    problems.append((at, "by_biome needs a climate (`climate:` in the preset)"))
                    break
                if name not in names:
                    known = ", ".join(sorted(names))
                    problems.append(((*at, name), f"unknown biome {name!r}; known: {known}"))
    return problems


def material_reference_problems(preset: PresetCore) -> list[tuple[tuple, str]]:
    """(key path, message) for every unknown material name or instance cycle."""
    known = set(BUILTIN_MATERIALS) | set(BUILTIN_INSTANCES) | set(preset.materials)
    problems: list[tuple[tuple, str]] = []

    def unknown(name: str) -> str:
        import difflib  # only for an error message

        names = sorted(known)
        # difflib is quadratic in effect over thousands of names: suggest only among few
        close = difflib.get_close_matches(name, names, n=1) if len(names) <= 256 else []
        listed = ", ".join(names) if len(names) <= 16 else ", ".join(names[:16]) + ", ..."
        hint = f" (did you mean {close[0]!r}?)" if close else f"; known: {listed}"
        return f"unknown material {name!r}{hint}"

    problems += _chain_problems(material_decls(preset.materials), unknown)
    if preset.albedo.enabled and preset.albedo.lod >= len(preset.planet.lods):
        problems.append(
            (
                ("albedo", "lod"),
                f"LOD {preset.albedo.lod} is not in planet.lods "
                f"(LOD0..LOD{len(preset.planet.lods) - 1})",
            )
        )
    for role in Assign.model_fields:
        name = getattr(preset.assign, role)
        if name not in known:
            problems.append((("assign", role), unknown(name)))
    if preset.rivers is not None:
        for key in ("material", "lake_material"):
            name = getattr(preset.rivers, key)
            if name not in known:
                problems.append((("rivers", key), unknown(name)))
    problems += _biome_problems(preset)
    output = getattr(preset, "output", None)  # added by preset_model
    tiles = output.tiles if output is not None else None
    if (
        tiles is not None
        and preset.section("climate") is not None
        and tiles.level > preset.planet.lods[0]
    ):
        problems.append(
            (
                ("output", "tiles", "level"),
                f"level {tiles.level} is finer than the planet's LOD0 (level "
                f"{preset.planet.lods[0]}), where the climate that gives tiles their biomes is",
            )
        )
    maps = getattr(getattr(preset, "output", None), "maps", None)
    if maps is not None and "biome" in maps.kinds and preset.section("climate") is None:
        i = maps.kinds.index("biome")
        problems.append(
            (
                ("output", "maps", "kinds", i),
                "a biome map needs a climate (`climate:` in the preset)",
            )
        )
    layers: list[tuple[tuple, str]] = []
    for kind in LAYERS.values():
        if kind.many:
            items = getattr(preset, kind.key)
            layers += [((kind.key, i, "material"), s.material) for i, s in enumerate(items)]
        else:
            layers.append(((kind.key, "material"), getattr(preset, kind.key).material))
    for path, name in layers:
        if name not in known:
            problems.append((path, unknown(name)))
    return problems
