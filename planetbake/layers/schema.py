"""Field types shared by the preset model and the layer kinds' sections.

Kept outside ``planetbake.preset`` so that a layer module can define its
section without importing the preset model, which is built from the layers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    GetCoreSchemaHandler,
    Strict,
    WithJsonSchema,
)
from pydantic_core import PydanticCustomError, core_schema

from ..color import parse_color

Float = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Int = Annotated[int, Strict()]
Bool = Annotated[bool, Strict()]
Range = tuple[Float, Float]
MaterialName = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]{0,63}$")]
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


class Frozen(BaseModel):
    """The base of every preset section: immutable, unknown keys refused.

    ``defer_build``: a section's validator is made when it is first validated
    on its own. A preset is validated by Preset's validator, which holds its
    sections' schemas inline, so the 19 section validators pydantic would
    otherwise build at import time (about 0.05 s of every fresh process) are
    mostly never built.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)


def ordered_range(lo: float, hi: float, name: str) -> Callable[[Any, tuple], tuple]:
    """A field validator: ``lo <= low <= high <= hi``."""

    def check(cls: Any, r: tuple[float, float]) -> tuple[float, float]:
        if not lo <= r[0] <= r[1] <= hi:
            raise ValueError(f"{name} must satisfy {lo} <= low <= high <= {hi}, got {list(r)}")
        return r

    return check


class Choice:
    """Annotation: a string that must be a key of a registry.

    ``keys`` is called at validation and at schema time, so the choices are
    the registry's keys at that moment (a kind registered later is accepted and
    listed) and no list of names is restated by hand.
    """

    def __init__(self, keys: Callable[[], Iterable[str]]) -> None:
        self.keys = keys

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.no_info_after_validator_function(
            self._check, core_schema.str_schema(strict=True)
        )

    def __get_pydantic_json_schema__(self, schema: Any, handler: Any) -> dict:
        return {"type": "string", "enum": list(self.keys())}

    def _check(self, value: str) -> str:
        keys = list(self.keys())
        if value not in keys:
            quoted = [repr(k) for k in keys]
            expected = (
                quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]
            )
            raise PydanticCustomError(
                "literal_error", "Input should be {expected}", {"expected": expected}
            )
        return value
