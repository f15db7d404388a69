"""Decoration layer kinds: the registry the preset, ``decorate`` and the docs read.

A layer kind is one module in this package that defines its preset section (a
frozen pydantic model), a ``place`` function and ends with one
``register(LayerKind(...))``; ``builtin.py`` imports the built-in modules in
preset order. From the registry come the preset's decoration keys
(``preset.model.preset_model``), ``planetbake schema``, the material
references checked at load time, and the Instancers of ``decorations.decorate``
(one per kind, its Role from the kind's family).

``place(section, index, world)`` converts its section once into the
generators' own frozen parameters and places with them; ``World`` holds what
it needs of the rest of the bake (seed, radius, terrain, sea, surface), made
once per bake from the preset (``pipeline``): no layer reads the preset.

This module imports nothing of planetbake at run time: the preset model is
built from it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    from ..assets.transforms import Instances
    from ..terrain.height import TerrainParams

Family = Literal["ground", "airborne", "ring"]  # = scene.Role values of instancers


@dataclass(frozen=True, eq=False)
class World:
    """What the decorate stage knows of the bake when layers are placed.

    seed: the preset's seed (every stream derives from it); radius: the
    planet's, scene units; terrain: the height function (``TerrainParams``);
    sea_radius: the exported ocean sphere's radius, or None without one;
    asset_lods: the prototypes' LOD ratios. surface: (F, 3, 3) float32
    triangles of the most detailed exported planet LOD (empty unless a ground
    layer is active); level: its icosphere level, or None; terrain_top:
    highest altitude of that surface, scene units. face_biome: (F,) uint8 the
    biome of each face of that surface, with ``biome_names``, or None without a
    climate; water: (W, 3, 3) triangles of the rivers and lakes, where nothing
    stands (None without); taken: (T, 3) float64 positions, scene units, of the
    instances the ground layers before this one placed (None: none), which a
    ground layer keeps its ``clearance`` from.
    """

    seed: int
    radius: float
    terrain: TerrainParams
    sea_radius: float | None
    asset_lods: tuple[float, ...]
    surface: Any
    level: int | None
    terrain_top: float
    face_biome: Any = None
    biome_names: tuple[str, ...] = ()
    water: Any = None
    taken: Any = None


@dataclass(frozen=True, eq=False)
class Placed:
    """What one layer section put down.

    asset: the asset kind meshed for the prototypes (``assets.asset_lods``);
    variants: prototypes of that kind; material: their material; instances:
    ``assets.transforms.Instances`` with prototype indices in 0..variants-1;
    scale: multiplies positions and scales (1 for scene units, the planet
    radius for instances placed in planet radii); params: the asset generator's
    frozen params for the prototypes (a layer's colours), or None for its defaults;
    tag: names the prototypes ``<asset>_<v>_<tag>`` (one section's sets of one
    asset, such as rocks by biome), or "" for the usual names.
    """

    asset: str
    variants: int
    material: str
    instances: Instances
    scale: float = 1.0
    params: Any = None
    tag: str = ""


Place = Callable[[Any, int, World], "Placed | tuple[Placed, ...]"]


@dataclass(frozen=True, eq=False)
class LayerKind:
    """One registered decoration layer kind.

    key: the preset key, also the Instancer's name; family: where the
    instances are (ground layers need the planet surface); section: the
    pydantic model of one section; many: the preset holds a list of sections
    (``max_items`` at most) instead of one; default: the preset's value when the
    key is absent (a section, or a tuple of them); place: (section, index in
    the list, World) -> Placed; a section with ``enabled: false`` is skipped;
    description: for the schema.
    """

    key: str
    family: Family
    section: type
    place: Place
    default: Callable[[], Any]
    many: bool = False
    max_items: int = 16
    description: str = ""

    def sections(self, preset: Any) -> list[tuple[int, Any]]:
        """(index, section) of this kind's active sections in ``preset``, in order."""
        value = getattr(preset, self.key)
        items = value if self.many else (value,)
        return [(i, s) for i, s in enumerate(items) if getattr(s, "enabled", True)]


@dataclass(frozen=True, eq=False)
class Section:
    """One active layer section of a bake: its kind, its index in the kind's list, and
    the section itself (a validated preset section)."""

    kind: LayerKind
    index: int
    section: Any


def active_sections(preset: Any) -> tuple[Section, ...]:
    """Every active section of every registered kind, in registry order: asked once
    per bake (``pipeline``), then handed to what decorates."""
    return tuple(Section(kind, i, s) for kind in LAYERS.values() for i, s in kind.sections(preset))


LAYERS: dict[str, LayerKind] = {}

# The built-in kinds in preset and scene order. The registry keeps this order
# whichever module Python happens to import first (a test or a worker process
# may import layers.clouds before the others), since the order reaches the
# canonical preset in every file's extras and so the output bytes; kinds
# registered later follow in the order they came. Each has the key that shows
# and hides it in ``planetbake view`` (planetbake/live/groups.py).
BUILTIN = {"vegetation": "v", "rocks": "k", "clouds": "c", "ring": "r"}


def register(kind: LayerKind) -> LayerKind:
    """Add ``kind`` to the registry (its key must be new)."""
    if kind.key in LAYERS:
        raise ValueError(f"layer kind {kind.key!r} is already registered")
    LAYERS[kind.key] = kind
    came = list(LAYERS)
    builtin = list(BUILTIN)
    rank = {k: (builtin.index(k) if k in BUILTIN else len(BUILTIN) + came.index(k)) for k in came}
    ordered = sorted(LAYERS.items(), key=lambda item: rank[item[0]])
    LAYERS.clear()
    LAYERS.update(ordered)
    return kind


@contextmanager
def registered(kind: LayerKind) -> Iterator[LayerKind]:
    """``kind`` registered for the duration of a ``with`` block (tests, plug-ins)."""
    register(kind)
    try:
        yield kind
    finally:
        del LAYERS[kind.key]


__all__ = [
    "LAYERS",
    "Family",
    "LayerKind",
    "Placed",
    "Section",
    "World",
    "active_sections",
    "register",
    "registered",
]
