"""The preset format: frozen pydantic models with documented defaults.

Every field's ``description`` is the documentation: ``planetbake schema``
turns it into a JSON Schema for editor completion. Units: lengths are in
planet radii unless a field says otherwise; colours are authored in sRGB.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    WithJsonSchema,
    field_validator,
)

from .colors import parse_color

Float = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Int = Annotated[int, Strict()]
Bool = Annotated[bool, Strict()]
Color = Annotated[
    tuple[float, float, float],
    BeforeValidator(parse_color),
    WithJsonSchema(
        {
            "anyOf": [
                {"type": "string", "pattern": "^#([0-9a-fA-F]{3}|[0-9a-fA-F]{6})$"},
                {
                    "type": "array",
                    "items": {"type": "number", "minimum": 0, "maximum": 1},
                    "minItems": 3,
                    "maxItems": 3,
                },
            ],
            "description": "sRGB colour: '#rrggbb', '#rgb' or [r, g, b] in [0, 1]",
        }
    ),
]
Shading = Literal["flat", "smooth"]

MAX_SUBDIVISION = 14  # = geometry.icosphere.MAX_LEVEL


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class NoiseLayer(_Frozen):
    """One fractal noise layer of the terrain height function."""

    kind: Literal["fbm", "hetero", "ridged"] = Field(
        "ridged",
        description="fbm: plain fractal sum; hetero: Musgrave's heterogeneous multifractal "
        "(smooth lowlands, jagged highlands); ridged: Musgrave's ridged multifractal",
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


def _default_layers() -> tuple[NoiseLayer, ...]:
    return (
        NoiseLayer(kind="hetero", weight=0.7, frequency=1.2, octaves=7),
        NoiseLayer(kind="ridged", weight=0.3, frequency=2.0, octaves=5),
    )


class Terrain(_Frozen):
    """Displacement of the unit icosphere along its radial normal."""

    max_deformation: Float = Field(
        0.12, ge=0, le=1, description="Largest displacement, in planet radii"
    )
    scale: Float = Field(2.0, ge=-16, le=16, description="Multiplies the summed noise")
    offset: Float = Field(-0.1, ge=-1, le=1, description="Added after scaling")
    sea_level: Float = Field(
        0.0, ge=-1, le=1, description="Sea level in height units (-1 deepest, 1 highest)"
    )
    layers: tuple[NoiseLayer, ...] = Field(
        default_factory=_default_layers, min_length=1, max_length=8
    )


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
    return tuple(Band(color=c, weight=w) for c, w in spec)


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


class Planet(_Frozen):
    """The planet body and its level-of-detail chain."""

    radius: Float = Field(1.0, gt=0, le=1e6, description="Radius at height 0, in scene units")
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
    """Phong-style parameters (the paper's section 2)."""

    diffuse: Color = Field((1.0, 1.0, 1.0), description="Diffuse colour (times vertex colour)")
    ambient: Color = Field((0.0, 0.0, 0.0), description="Ambient colour (kept in extras)")
    specular: Color = Field((0.1, 0.1, 0.1), description="Specular colour")
    shininess: Float = Field(16.0, ge=0, le=10000, description="Phong specular power n")
    emissive: Color = Field((0.0, 0.0, 0.0), description="Emissive colour")
    emissive_strength: Float = Field(1.0, ge=0, le=1000, description="Multiplies emissive")
    opacity: Float = Field(1.0, ge=0, le=1, description="1 opaque; below 1 alpha-blended")


def _ocean_material() -> PhongMaterial:
    return PhongMaterial(
        diffuse=(0.12, 0.35, 0.65), specular=(0.6, 0.6, 0.6), shininess=120.0, opacity=0.7
    )


class Materials(_Frozen):
    """The materials the planet's meshes use."""

    terrain: PhongMaterial = Field(default_factory=PhongMaterial)
    ocean: PhongMaterial = Field(default_factory=_ocean_material)


class Output(_Frozen):
    """What files a bake writes."""

    formats: tuple[Literal["glb", "gltf"], ...] = Field(
        ("glb",), min_length=1, description="glb: binary glTF; gltf: JSON + .bin"
    )
    lod_files: Bool = Field(True, description="Also write planet_LOD<i> files, one per LOD")


class Preset(_Frozen):
    """A complete, validated bake description."""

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
    materials: Materials = Field(default_factory=Materials)
    output: Output = Field(default_factory=Output)

    def canonical(self) -> dict:
        """The preset as plain JSON data (every default filled in)."""
        return self.model_dump(mode="json")
