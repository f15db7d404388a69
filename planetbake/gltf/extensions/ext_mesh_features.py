"""EXT_mesh_features: feature IDs per vertex (the tiles' ids, tiles.glb).

Published by Cesium (CesiumGS/glTF, ``extensions/2.0/Vendor/EXT_mesh_features``,
branch ``proposal-EXT_mesh_features`` at 7ad354c; status Draft), so it is declared
in extensionsUsed and never required. On a primitive: ``featureIds``, at least one,
each with ``featureCount`` (>= 1, required: the number of distinct features),
``nullFeatureId`` (>= 0), ``label`` (an identifier), ``attribute`` (>= 0: the
vertex attribute ``_FEATURE_ID_<attribute>``, a SCALAR accessor, not normalized)
or ``texture``, and ``propertyTable`` (an index into EXT_structural_metadata's
tables). planetbake's ids reach 655,361, past UNSIGNED_SHORT, and glTF forbids
UNSIGNED_INT vertex attributes: they are FLOAT, exact below 2^24 (the extension's
own implementation note).
"""

from __future__ import annotations

import re

from ..constants import FLOAT
from ..spec import P

NAME = "EXT_mesh_features"
FEATURE_ID = "EXT_mesh_features.featureId"
SCHEMA = {"featureIds": P("arr", True, ref=P("obj", ref=FEATURE_ID), n_min=1)}
SPECS = {
    FEATURE_ID: {
        "featureCount": P("int", True, lo=1),
        "nullFeatureId": P("int", lo=0),
        "label": P("str"),
        "attribute": P("int", lo=0),
        "texture": P("any"),
        "propertyTable": P("int", lo=0),
    }
}
IDENTIFIER = re.compile(r"^[a-zA-Z_][a-zA-Z0-9_]*$")
# Exact as float32: every integer below 2^24.
MAX_FLOAT_ID = 1 << 24


def _list(value: object) -> list:
    return value if isinstance(value, list) else []


def _dict(value: object) -> dict:
    return value if isinstance(value, dict) else {}


def attribute_name(index: int) -> str:
    """The vertex attribute of feature ID set ``attribute: index``: _FEATURE_ID_<index>."""
    return f"_FEATURE_ID_{index}"


def write(prim: dict, attribute: int, feature_count: int, table: int | None, label: str) -> None:
    """Declare on ``prim`` (in place) one feature ID set read from _FEATURE_ID_<attribute>,
    of ``feature_count`` features, its properties in table ``table``."""
    entry: dict = {"featureCount": int(feature_count), "attribute": attribute, "label": label}
    if table is not None:
        entry["propertyTable"] = table
    prim.setdefault("extensions", {})[NAME] = {"featureIds": [entry]}


def feature_ids(prim: dict) -> list[dict]:
    """The (schema-checked) feature ID sets of a primitive, or []."""
    ext = (prim.get("extensions") or {}).get(NAME)
    ids = ext.get("featureIds") if isinstance(ext, dict) else None
    return [f for f in ids if isinstance(f, dict)] if isinstance(ids, list) else []


def problems(doc: dict) -> list[tuple[str, str]]:
    """(pointer, message) of the rules the schema does not hold: a label is an
    identifier; an attribute set names a _FEATURE_ID_<n> attribute of its primitive, a
    SCALAR accessor, not normalized (FLOAT only below 2^24 features); a property
    table index is one of EXT_structural_metadata's; the extension declared, never
    required (a Draft)."""
    out: list[tuple[str, str]] = []
    accessors = _list(doc.get("accessors"))
    root = _dict(doc.get("extensions")).get("EXT_structural_metadata")
    tables = root.get("propertyTables") if isinstance(root, dict) else None
    n_tables = len(tables) if isinstance(tables, list) else 0
    found = False
    for m, mesh in enumerate(doc.get("meshes") or []):
        for p, prim in enumerate((mesh or {}).get("primitives") or []):
            if not isinstance(prim, dict):
                continue
            base = f"/meshes/{m}/primitives/{p}/extensions/{NAME}/featureIds"
            attrs = _dict(prim.get("attributes"))
            for i, fid in enumerate(feature_ids(prim)):
                found = True
                here = f"{base}/{i}"
                label = fid.get("label")
                if isinstance(label, str) and not IDENTIFIER.match(label):
                    out.append((f"{here}/label", f"{label!r} is not an identifier"))
                table = fid.get("propertyTable")
                if isinstance(table, int) and not 0 <= table < n_tables:
                    out.append(
                        (f"{here}/propertyTable", f"table {table}, but there are {n_tables}")
                    )
                index = fid.get("attribute")
                if not isinstance(index, int):
                    continue
                name = attribute_name(index)
                acc_index = attrs.get(name)
                if not isinstance(acc_index, int) or not 0 <= acc_index < len(accessors):
                    out.append((f"{here}/attribute", f"the primitive has no {name} accessor"))
                    continue
                acc = _dict(accessors[acc_index])
                if acc.get("type") != "SCALAR" or acc.get("normalized"):
                    out.append(
                        (
                            f"/accessors/{acc_index}",
                            f"{name} is not a SCALAR, unnormalized accessor",
                        )
                    )
                count = fid.get("featureCount")
                if acc.get("componentType") == FLOAT and isinstance(count, int):
                    if count > MAX_FLOAT_ID:
                        out.append((f"{here}/featureCount", f"{count} ids are not exact as FLOAT"))
    used = _list(doc.get("extensionsUsed"))
    required = doc.get("extensionsRequired")
    if found and NAME not in used:
        out.append(("/extensionsUsed", f"{NAME} is used but not declared"))
    if isinstance(required, list) and NAME in required:
        out.append(("/extensionsRequired", f"{NAME} is a Draft extension: never required"))
    return out
