"""The record the schema check reads: one property of a glTF object.

Kept apart from schema.py so that each extension module can declare its own
properties (``SCHEMA``) without importing the checker.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class P:
    """A property: kind ('int', 'num', 'str', 'bool', 'obj', 'arr', 'id', 'map', 'any'),
    whether required, and its constraints. ``ref``: the object spec (obj), the
    collection ids point into (id, and map values), or the item spec (arr)."""

    kind: str
    required: bool = False
    enum: tuple = ()
    lo: float | None = None
    hi: float | None = None
    ref: str | P | None = None
    n_min: int = 0
    n_max: int | None = None
    unique: bool = False
    multiple_of: int | None = None

    def kind_name(self) -> str:
        return _KIND_NAMES.get(self.kind, self.kind)


_KIND_NAMES = {"id": "index (integer)", "map": "object of indices", "obj": "object",
               "arr": "array", "num": "number", "int": "integer", "str": "string",
               "bool": "boolean"}  # fmt: skip


def ref(collection: str, required: bool = False) -> P:
    """An index into the top-level array ``collection``."""
    return P("id", required, ref=collection)


def nums(n: int, lo: float | None = None, hi: float | None = None, n_max: int | None = None) -> P:
    """An array of ``n`` (up to ``n_max``) numbers in [lo, hi]."""
    return P("arr", ref=P("num", lo=lo, hi=hi), n_min=n, n_max=n if n_max is None else n_max)


TEXTURE_INFO = {"index": ref("textures", True), "texCoord": P("int", lo=0)}
