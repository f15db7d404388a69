"""Vegetation: a list of tree layers, one species each, placed by the geography."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Annotated

from pydantic import Field

from . import LayerKind, Placed, World, register
from .ground import Scatter, place_on_ground
from .schema import Choice, Color, MaterialName


def _species() -> Iterable[str]:
    # Imported when a tree layer is validated (or the schema drawn), not with the
    # preset model: a preset without vegetation never loads the tree generators.
    from ..assets.trees import SPECIES

    return SPECIES


SpeciesName = Annotated[str, Choice(_species)]


class TreeLayer(Scatter):
    """One species of tree or plant, placed by the geography."""

    kind: SpeciesName = Field(description="Tree species (a key of assets.trees.SPECIES)")
    material: MaterialName = Field("foliage", description="Material (multiplies vertex colours)")
    foliage: Color | None = Field(
        None, description="Leaf, needle, frond or cactus colour (sRGB), instead of the species' own"
    )
    bark: Color | None = Field(
        None, description="Trunk and branch colour (sRGB), instead of the species' own"
    )

    def params(self) -> object:
        """The species' generator params with this layer's colours, or None (its own)."""
        from ..assets.trees import SPECIES
        from ..color import srgb_to_linear

        def lin(c: tuple[float, float, float] | None) -> tuple[float, float, float] | None:
            return None if c is None else tuple(float(x) for x in srgb_to_linear(c))  # type: ignore[return-value]

        return SPECIES[self.kind].coloured(lin(self.foliage), lin(self.bark))


def _default() -> tuple[TreeLayer, ...]:
    return (
        TreeLayer(kind="palm", height=(0.0, 0.12), latitude=(0, 35), size=0.035, spacing=0.08),
        TreeLayer(kind="broadleaf", height=(0.05, 0.45), latitude=(0, 60), size=0.035),
        TreeLayer(kind="conifer", height=(0.3, 0.75), latitude=(20, 80), size=0.04),
        TreeLayer(kind="bush", height=(0.02, 0.6), size=0.018, spacing=0.07, moisture=(-1, 0.2)),
    )


def place(layer: TreeLayer, index: int, world: World) -> Placed:
    """Upright trees; layer ``index`` draws from the streams ``vegetation/<index>/<kind>``."""
    name = f"vegetation/{index}/{layer.kind}"
    placed = place_on_ground(layer, name, layer.variants, "radial", world)
    return Placed(layer.kind, layer.variants, layer.material, placed, params=layer.params())


register(
    LayerKind(
        "vegetation",
        "ground",
        TreeLayer,
        place,
        _default,
        many=True,
        max_items=16,
        description="Tree layers, one species each",
    )
)
