"""EXT_structural_metadata: a schema of classes and property tables (the tiles'
id, altitude, land and biome, tiles.glb).

Published by Cesium (CesiumGS/glTF, ``extensions/2.0/Vendor/EXT_structural_metadata``,
branch ``proposal-EXT_structural_metadata`` at d757b9c; the binary layout in
CesiumGS/3d-tiles ``specification/Metadata``; status Draft), so it is declared in
extensionsUsed and never required. On the root: ``schema`` (or ``schemaUri``, not
both), ``propertyTables`` (each: ``class``, ``count`` >= 1, ``properties`` by class
property id, each ``values`` a buffer view, little-endian, tightly packed, its byte
offset a multiple of its component size). planetbake writes numbers and enums only:
``land`` is UINT8 0/1, not BOOLEAN (loaders.gl 4.5 refuses BOOLEAN properties), and
the biome an ENUM of valueType UINT8. The GLB chunks of a file with this extension
are padded to 8 bytes (the spec's "Binary Data Storage").
"""

from __future__ import annotations

import re

import numpy as np

from ..spec import P

NAME = "EXT_structural_metadata"
TABLE = "EXT_structural_metadata.propertyTable"
SCHEMA_SPEC = "EXT_structural_metadata.schema"
SCHEMA = {
    "schema": P("obj", ref=SCHEMA_SPEC),
    "schemaUri": P("str"),
    "propertyTables": P("arr", ref=P("obj", ref=TABLE), n_min=1),
    "propertyTextures": P("arr", n_min=1),
    "propertyAttributes": P("arr", n_min=1),
}
SPECS = {
    SCHEMA_SPEC: {
        "id": P("str", True),
        "name": P("str"),
        "description": P("str"),
        "version": P("str"),
        "classes": P("any"),  # objects by id: held by ``problems``
        "enums": P("any"),
    },
    TABLE: {
        "name": P("str"),
        "class": P("str", True),
        "count": P("int", True, lo=1),
        "properties": P("any"),
    },
}
IDENTIFIER = re.compile(r"^[a-zA-Z_][a-zA-Z0-9_]*$")
TYPES = ("SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT3", "MAT4", "STRING", "BOOLEAN", "ENUM")
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
COMPONENTS: dict[str, np.dtype] = {
    name: np.dtype(code)
    for name, code in (
        ("INT8", "<i1"), ("UINT8", "<u1"), ("INT16", "<i2"), ("UINT16", "<u2"),
        ("INT32", "<i4"), ("UINT32", "<u4"), ("INT64", "<i8"), ("UINT64", "<u8"),
        ("FLOAT32", "<f4"), ("FLOAT64", "<f8"),
    )
}  # fmt: skip
ENUM_VALUE_TYPES = ("INT8", "UINT8", "INT16", "UINT16", "INT32", "UINT32", "INT64", "UINT64")
PROPERTY_KEYS = ("values", "arrayOffsets", "stringOffsets", "arrayOffsetType", "stringOffsetType")
CLASS_PROPERTY_KEYS = (
    "name", "description", "type", "componentType", "enumType", "array", "count", "normalized",
    "offset", "scale", "max", "min", "required", "noData", "default", "semantic",
    "extensions", "extras",
)  # fmt: skip


def _dict(value: object) -> dict:
    return value if isinstance(value, dict) else {}


def _list(value: object) -> list:
    return value if isinstance(value, list) else []


def root(doc: dict) -> dict | None:
    """The document's extension object, or None."""
    ext = _dict(doc.get("extensions")).get(NAME)
    return ext if isinstance(ext, dict) else None


def element(prop: dict, enums: dict) -> tuple[np.dtype, int] | None:
    """(dtype, components per element) of a fixed-size numeric or enum class property;
    None for the others (STRING, BOOLEAN, variable-length arrays) or an unknown type."""
    kind = prop.get("type")
    if kind == "ENUM":
        enum = _dict(enums.get(prop.get("enumType")))
        dtype = COMPONENTS.get(enum.get("valueType", "UINT16"))
        width = 1
    elif kind in WIDTHS:
        dtype = COMPONENTS.get(prop.get("componentType"))  # type: ignore[arg-type]
        width = WIDTHS[kind]
    else:
        return None
    if dtype is None:
        return None
    if prop.get("array"):
        if not isinstance(prop.get("count"), int):
            return None
        width *= prop["count"]
    return dtype, width


def _view_bytes(doc: dict, buffers: tuple, index: object) -> tuple[memoryview, int] | None:
    views = _list(doc.get("bufferViews"))
    if not isinstance(index, int) or not 0 <= index < len(views):
        return None
    view = _dict(views[index])
    buf = view.get("buffer")
    if not isinstance(buf, int) or not 0 <= buf < len(buffers) or buffers[buf] is None:
        return None
    start, length = view.get("byteOffset", 0), view.get("byteLength", 0)
    data = memoryview(buffers[buf])
    if not isinstance(start, int) or not isinstance(length, int) or start + length > len(data):
        return None
    return data[start : start + length], start


def column(doc: dict, buffers: tuple, table: int, name: str) -> np.ndarray:
    """The values (count,) or (count, components) of property ``name`` of property
    table ``table``, for a document without ``problems``; ValueError otherwise."""
    ext = root(doc) or {}
    tab = _dict((ext.get("propertyTables") or [])[table])
    schema = _dict(ext.get("schema"))
    prop = _dict(
        _dict(_dict(_dict(schema.get("classes")).get(tab.get("class"))).get("properties")).get(name)
    )
    shape = element(prop, _dict(schema.get("enums")))
    got = _view_bytes(doc, buffers, _dict(_dict(tab.get("properties")).get(name)).get("values"))
    if shape is None or got is None:
        raise ValueError(f"property table {table} has no readable property {name!r}")
    dtype, width = shape
    values = np.frombuffer(got[0], dtype, int(tab["count"]) * width)
    return values.reshape(-1, width) if width > 1 else values


def problems(doc: dict, buffers: tuple) -> list[tuple[str, str]]:
    """(pointer, message) of the extension's schema and binary rules the generic
    schema check does not hold: schema or schemaUri (one); identifiers; class
    property types, component types and enum references; enums' value types and
    unique names and values; each table's class, and its properties (each a class
    property, the required ones present) with values of exactly count elements (a
    fixed-size type's bytes; BOOLEAN ceil(count / 8); STRING count + 1 monotone
    offsets), each view's offset a multiple of its component size, no NaN or
    infinite number; declared in extensionsUsed, never required (a Draft)."""
    ext = root(doc)
    out: list[tuple[str, str]] = []
    if ext is None:
        return out
    base = f"/extensions/{NAME}"
    used = _list(doc.get("extensionsUsed"))
    if NAME not in used:
        out.append(("/extensionsUsed", f"{NAME} is used but not declared"))
    if NAME in (doc.get("extensionsRequired") or []):
        out.append(("/extensionsRequired", f"{NAME} is a Draft extension: never required"))
    if ("schema" in ext) == ("schemaUri" in ext):
        out.append((base, "expected exactly one of schema and schemaUri"))
    schema = _dict(ext.get("schema"))
    for key in ("classes", "enums"):
        if key in schema and (not isinstance(schema[key], dict) or not schema[key]):
            out.append((f"{base}/schema/{key}", "expected an object of at least one entry"))
    for t, table in enumerate(ext.get("propertyTables") or []):
        if "properties" in _dict(table) and not isinstance(table["properties"], dict):
            out.append((f"{base}/propertyTables/{t}/properties", "expected an object"))
    if "id" in schema and not IDENTIFIER.match(str(schema["id"])):
        out.append((f"{base}/schema/id", f"{schema['id']!r} is not an identifier"))
    enums = _dict(schema.get("enums"))
    for eid, enum in enums.items():
        here = f"{base}/schema/enums/{eid}"
        enum = _dict(enum)
        if not IDENTIFIER.match(eid):
            out.append((here, f"{eid!r} is not an identifier"))
        if enum.get("valueType", "UINT16") not in ENUM_VALUE_TYPES:
            out.append((f"{here}/valueType", f"{enum.get('valueType')!r} is not an integer type"))
        values = enum.get("values")
        if not isinstance(values, list) or not values:
            out.append((f"{here}/values", "expected at least one value"))
            continue
        names = [_dict(v).get("name") for v in values]
        numbers = [_dict(v).get("value") for v in values]
        if not all(isinstance(n, str) for n in names) or not all(
            isinstance(v, int) and not isinstance(v, bool) for v in numbers
        ):
            out.append((f"{here}/values", "each value needs a string name and an integer value"))
        elif len(set(names)) != len(names) or len(set(numbers)) != len(numbers):
            out.append((f"{here}/values", "names and values must be unique"))
    classes = _dict(schema.get("classes"))
    for cid, cls in classes.items():
        here = f"{base}/schema/classes/{cid}"
        if not IDENTIFIER.match(cid):
            out.append((here, f"{cid!r} is not an identifier"))
        for pid, prop in _dict(_dict(cls).get("properties")).items():
            where = f"{here}/properties/{pid}"
            prop = _dict(prop)
            if not IDENTIFIER.match(pid):
                out.append((where, f"{pid!r} is not an identifier"))
            extra = sorted(set(prop) - set(CLASS_PROPERTY_KEYS))
            if extra:
                out.append((where, f"unexpected properties {extra}"))
            kind = prop.get("type")
            if kind not in TYPES:
                out.append((f"{where}/type", f"{kind!r} is not one of {list(TYPES)}"))
            elif kind in WIDTHS and prop.get("componentType") not in COMPONENTS:
                out.append((f"{where}/componentType", f"{prop.get('componentType')!r} for {kind}"))
            elif kind == "ENUM" and prop.get("enumType") not in enums:
                out.append((f"{where}/enumType", f"{prop.get('enumType')!r} is not an enum"))
            if kind == "BOOLEAN" and "noData" in prop:
                out.append((f"{where}/noData", "BOOLEAN properties have no noData"))
    tables = _list(ext.get("propertyTables"))
    for t, table in enumerate(tables):
        out += _table_problems(
            doc, buffers, f"{base}/propertyTables/{t}", _dict(table), classes, enums
        )
    return out


def _table_problems(
    doc: dict, buffers: tuple, here: str, table: dict, classes: dict, enums: dict
) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    cls = classes.get(table.get("class"))
    if not isinstance(cls, dict):
        return [(f"{here}/class", f"{table.get('class')!r} is not a class of the schema")]
    count = table.get("count")
    if not isinstance(count, int) or count < 1:
        return out  # the schema check reports it
    declared = _dict(cls.get("properties"))
    props = _dict(table.get("properties"))
    for pid, prop in declared.items():
        if _dict(prop).get("required") and pid not in props:
            out.append((f"{here}/properties", f"required property {pid!r} is missing"))
    for pid, entry in props.items():
        where = f"{here}/properties/{pid}"
        entry = _dict(entry)
        if pid not in declared:
            out.append((where, f"{pid!r} is not a property of class {table.get('class')!r}"))
            continue
        extra = sorted(
            set(entry) - {*PROPERTY_KEYS, "extensions", "extras", "offset", "scale", "min", "max"}
        )
        if extra:
            out.append((where, f"unexpected properties {extra}"))
        if "values" not in entry:
            out.append((where, "required property 'values' is missing"))
            continue
        got = _view_bytes(doc, buffers, entry["values"])
        if got is None:
            out.append((f"{where}/values", f"buffer view {entry['values']!r} is not readable"))
            continue
        data, offset = got
        prop = _dict(declared[pid])
        kind = prop.get("type")
        shape = element(prop, enums)
        if shape is not None:
            dtype, width = shape
            want = count * width * dtype.itemsize
            if offset % dtype.itemsize:
                out.append(
                    (
                        f"{where}/values",
                        f"byte offset {offset} is not a multiple of {dtype.itemsize}",
                    )
                )
            if len(data) != want:
                out.append(
                    (
                        f"{where}/values",
                        f"{len(data)} bytes; {count} x {width} {dtype.name} need {want}",
                    )
                )
                continue
            values = np.frombuffer(data, dtype)
            if dtype.kind == "f" and not np.isfinite(values).all():
                out.append((f"{where}/values", "NaN or infinite values are never allowed"))
            if kind == "ENUM":
                allowed = {
                    _dict(v).get("value")
                    for v in _dict(enums.get(prop.get("enumType"))).get("values") or []
                }
                bad = sorted(set(np.unique(values).tolist()) - allowed)
                if bad:
                    out.append(
                        (
                            f"{where}/values",
                            f"{bad[:5]} are not values of enum {prop.get('enumType')!r}",
                        )
                    )
        elif kind == "BOOLEAN" and not prop.get("array"):
            if len(data) != (count + 7) // 8:
                out.append(
                    (
                        f"{where}/values",
                        f"{len(data)} bytes; {count} booleans need {(count + 7) // 8}",
                    )
                )
        elif kind == "STRING" and not prop.get("array"):
            out += _string_problems(doc, buffers, where, entry, count, len(data))
    return out


def _string_problems(
    doc: dict, buffers: tuple, where: str, entry: dict, count: int, size: int
) -> list[tuple[str, str]]:
    dtype = COMPONENTS.get(entry.get("stringOffsetType", "UINT32"))
    got = _view_bytes(doc, buffers, entry.get("stringOffsets"))
    if dtype is None or got is None:
        return [(f"{where}/stringOffsets", "missing or unreadable string offsets")]
    if len(got[0]) != (count + 1) * dtype.itemsize:
        return [(f"{where}/stringOffsets", f"{len(got[0])} bytes; {count + 1} offsets needed")]
    offsets = np.frombuffer(got[0], dtype).astype(np.int64)
    if offsets[0] != 0 or (np.diff(offsets) < 0).any() or offsets[-1] != size:
        return [(f"{where}/stringOffsets", "offsets are not monotone from 0 to the values' length")]
    return []
