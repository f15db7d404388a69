"""The preset format: frozen pydantic models with documented defaults.

Every field's ``description`` is the documentation: ``planetbake schema``
turns it into a JSON Schema for editor completion. Units: lengths are in
planet radii unless a field says otherwise; colours are authored in sRGB.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    WithJsonSchema,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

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

MaterialName = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]{0,63}$")]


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


class Assign(_Frozen):
    """Which material (or instance) each generated mesh uses."""

    terrain: MaterialName = "terrain"
    ocean: MaterialName = "ocean"


TreeKind = Literal["conifer", "broadleaf", "palm", "bush", "cactus", "dead"]
Range = tuple[Float, Float]


def _ordered_range(lo: float, hi: float, name: str):
    def check(r: tuple[float, float]) -> tuple[float, float]:
        if not lo <= r[0] <= r[1] <= hi:
            raise ValueError(f"{name} must satisfy {lo} <= low <= high <= {hi}, got {list(r)}")
        return r

    return check


class _Scatter(_Frozen):
    """Where a layer of ground assets may stand (Poisson-disk sites, then rules)."""

    variants: Int = Field(3, ge=1, le=16, description="Different meshes generated for the layer")
    size: Float = Field(0.03, gt=0, le=1, description="Instance height, in planet radii")
    spacing: Float = Field(
        0.05, gt=0.005, lt=2, description="Least distance between sites on the unit sphere"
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

    _h = field_validator("height")(classmethod(lambda cls, v: _ordered_range(0, 2, "height")(v)))
    _lat = field_validator("latitude")(
        classmethod(lambda cls, v: _ordered_range(0, 90, "latitude")(v))
    )
    _m = field_validator("moisture")(
        classmethod(lambda cls, v: _ordered_range(-1, 1, "moisture")(v))
    )


class TreeLayer(_Scatter):
    """One species of tree or plant, placed by the geography."""

    kind: TreeKind = Field(description="Tree kind: conifer, broadleaf, palm, bush, cactus, dead")
    material: MaterialName = Field("foliage", description="Material (multiplies vertex colours)")


class RockLayer(_Scatter):
    """Rocks, aligned to the surface normal."""

    enabled: Bool = True
    size: Float = Field(0.015, gt=0, le=1, description="Rock height, in planet radii")
    spacing: Float = Field(0.06, gt=0.005, lt=2, description="Least distance between rocks")
    max_slope: Float = Field(60.0, ge=0, le=90, description="Steepest ground, in degrees")
    height: Range = Field((0.0, 2.0), description="Band of height above sea level")
    material: MaterialName = "rock"


class CloudLayer(_Frozen):
    """Clouds of icosphere puffs in a shell above the highest terrain."""

    enabled: Bool = True
    variants: Int = Field(4, ge=1, le=16)
    spacing: Float = Field(0.3, gt=0.02, lt=2, description="Least distance between cloud centres")
    coverage: Float = Field(0.45, ge=0, le=1, description="Share of sites with a cloud")
    radius: Float = Field(1.22, gt=1, le=4, description="Shell radius, in planet radii")
    size: Float = Field(0.16, gt=0, le=2, description="Cloud length, in planet radii")
    material: MaterialName = "cloud"


class RingLayer(_Frozen):
    """A ring of instanced rocks: a piecewise radial density with gaps."""

    enabled: Bool = False
    variants: Int = Field(4, ge=1, le=16)
    edges: tuple[Float, ...] = Field(
        (1.5, 1.75, 1.82, 2.2), min_length=2, max_length=33,
        description="Band edges in planet radii, increasing",
    )  # fmt: skip
    density: tuple[Float, ...] = Field(
        (1.0, 0.0, 0.7), min_length=1, max_length=32,
        description="Relative surface density per band (0: a gap), len(edges) - 1 entries",
    )  # fmt: skip
    count: Int = Field(3000, ge=1, le=200000, description="Number of ring rocks")
    thickness: Float = Field(0.01, ge=0, le=1, description="Gaussian sigma, in planet radii")
    tilt: Float = Field(20.0, ge=-90, le=90, description="Ring plane tilt, in degrees")
    size_range: Range = Field((0.004, 0.03), description="Rock diameters, in planet radii")
    size_exponent: Float = Field(3.0, gt=0, le=10, description="Power-law exponent of sizes")
    material: MaterialName = "ring"

    @model_validator(mode="after")
    def _bands(self) -> RingLayer:
        e = self.edges
        if any(b <= a for a, b in zip(e, e[1:], strict=False)) or e[0] <= 0:
            raise ValueError(f"edges must be positive and increasing, got {list(e)}")
        if len(self.density) != len(e) - 1:
            raise ValueError(f"density needs {len(e) - 1} entries (one per band)")
        if not any(d > 0 for d in self.density) or any(d < 0 for d in self.density):
            raise ValueError("density must be >= 0 with at least one band above 0")
        if not 0 < self.size_range[0] <= self.size_range[1]:
            raise ValueError("size_range must satisfy 0 < low <= high")
        return self


def _default_vegetation() -> tuple[TreeLayer, ...]:
    return (
        TreeLayer(kind="palm", height=(0.0, 0.12), latitude=(0, 35), size=0.035, spacing=0.08),
        TreeLayer(kind="broadleaf", height=(0.05, 0.45), latitude=(0, 60), size=0.035),
        TreeLayer(kind="conifer", height=(0.3, 0.75), latitude=(20, 80), size=0.04),
        TreeLayer(kind="bush", height=(0.02, 0.6), size=0.018, spacing=0.07, moisture=(-1, 0.2)),
    )


class Albedo(_Frozen):
    """Optional albedo bake: one planet LOD UV-unwrapped (xatlas), its colours in a texture."""

    enabled: Bool = False
    lod: Int = Field(1, ge=0, le=7, description="Which LOD of planet.lods (0 = most detailed)")
    size: Int = Field(512, ge=16, le=8192, description="Texture width and height in pixels")


class Output(_Frozen):
    """What files a bake writes."""

    formats: tuple[Literal["glb", "gltf", "usdc", "usda", "usdz"], ...] = Field(
        ("glb", "usdc"),
        min_length=1,
        description="glb: binary glTF; gltf: JSON + .bin; usdc / usda: USD layers "
        "(binary / text, assets in assets/); usdz: one USD package",
    )
    lod_files: Bool = Field(
        True, description="glTF formats: also write planet_LOD<i> files, one per LOD"
    )
    instancing: Literal["gpu", "nodes"] = Field(
        "gpu",
        description="glTF instances: gpu (EXT_mesh_gpu_instancing) or nodes (one plain node "
        "each, for engines without the extension); USD always uses a PointInstancer",
    )
    asset_lods: tuple[Float, ...] = Field(
        (1.0, 0.5, 0.25), min_length=1, max_length=6,
        description="Face ratio of each asset LOD (assets/<kind>_<variant> files)",
    )  # fmt: skip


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
    materials: dict[MaterialName, MaterialDecl] = Field(
        default_factory=dict,
        description="Materials and instances by name; built-ins: " + ", ".join(BUILTIN_MATERIALS),
    )
    assign: Assign = Field(default_factory=Assign)
    albedo: Albedo = Field(default_factory=Albedo)
    vegetation: tuple[TreeLayer, ...] = Field(default_factory=_default_vegetation, max_length=16)
    rocks: RockLayer = Field(default_factory=RockLayer)
    clouds: CloudLayer = Field(default_factory=CloudLayer)
    ring: RingLayer = Field(default_factory=lambda: RingLayer(enabled=True))
    output: Output = Field(default_factory=Output)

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
    def _references(self) -> Preset:
        for path, message in material_reference_problems(self):
            raise PydanticCustomError("reference", message, {"path": path})
        return self

    def canonical(self) -> dict:
        """The preset as plain JSON data (every default filled in)."""
        return self.model_dump(mode="json")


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
            problems.append((where, f"an instance chain {depth[name]:,} materials deep, over "
                             f"the limit of {MAX_INSTANCE_DEPTH}"))  # fmt: skip
    return problems


def material_reference_problems(preset: Preset) -> list[tuple[tuple, str]]:
    """(key path, message) for every unknown material name or instance cycle."""
    known = set(BUILTIN_MATERIALS) | set(preset.materials)
    problems: list[tuple[tuple, str]] = []

    def unknown(name: str) -> str:
        names = sorted(known)
        # difflib is quadratic in effect over thousands of names: suggest only among few
        close = difflib.get_close_matches(name, names, n=1) if len(names) <= 256 else []
        listed = ", ".join(names) if len(names) <= 16 else ", ".join(names[:16]) + ", ..."
        hint = f" (did you mean {close[0]!r}?)" if close else f"; known: {listed}"
        return f"unknown material {name!r}{hint}"

    problems += _chain_problems(preset.materials, unknown)
    if preset.albedo.enabled and preset.albedo.lod >= len(preset.planet.lods):
        problems.append((("albedo", "lod"), f"LOD {preset.albedo.lod} is not in planet.lods "
                         f"(LOD0..LOD{len(preset.planet.lods) - 1})"))  # fmt: skip
    for role in Assign.model_fields:
        name = getattr(preset.assign, role)
        if name not in known:
            problems.append((("assign", role), unknown(name)))
    layers = [(("vegetation", i, "material"), t.material) for i, t in enumerate(preset.vegetation)]
    layers += [((k, "material"), getattr(preset, k).material) for k in ("rocks", "clouds", "ring")]
    for path, name in layers:
        if name not in known:
            problems.append((path, unknown(name)))
    return problems
