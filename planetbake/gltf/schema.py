"""A compact glTF 2.0 JSON-schema check, offline: the parts of the Khronos schema
that matter for the files planetbake writes and engines read.

Types, required properties, enums, numeric ranges, array lengths, unexpected
properties, and every index reference (accessor -> bufferView -> buffer,
primitive -> accessors and material, node -> mesh and children, textures ->
images and samplers, MSFT_lod ids, EXT_mesh_gpu_instancing attributes).
Returns (kind, JSON pointer, message) with kind 'schema' or 'reference'.
"""

from __future__ import annotations

import math

from ..guarded import clip
from .constants import (
    ACCESSOR_TYPES,
    COMPONENT_TYPES,
    INDEX_COMPONENT_TYPES,
    MAG_FILTERS,
    MIN_FILTERS,
    MODES,
    TARGETS,
    WRAPS,
)
from .extensions import EXTENSIONS
from .spec import TEXTURE_INFO, P
from .spec import nums as _nums
from .spec import ref as _id

# The largest integer a reader takes for an offset, length or count (2^53, the
# largest a JSON number holds exactly); the byte ranges are checked against the
# bytes present by the reader.
MAX_INT = 2**53


def _list(item: str | P, required: bool = False) -> P:
    inner = item if isinstance(item, P) else P("obj", ref=item)
    return P("arr", required, ref=inner, n_min=1)


SPECS: dict[str, dict[str, P]] = {
    "root": {
        "asset": P("obj", True, ref="asset"),
        "extensionsUsed": P("arr", ref=P("str"), n_min=1, unique=True),
        "extensionsRequired": P("arr", ref=P("str"), n_min=1, unique=True),
        "accessors": _list("accessor"),
        "animations": _list(P("any")),
        "buffers": _list("buffer"),
        "bufferViews": _list("bufferView"),
        "cameras": _list("camera"),
        "images": _list("image"),
        "materials": _list("material"),
        "meshes": _list("mesh"),
        "nodes": _list("node"),
        "samplers": _list("sampler"),
        "scene": _id("scenes"),
        "scenes": _list("scene"),
        "skins": _list(P("any")),
        "textures": _list("texture"),
    },
    "asset": {
        "version": P("str", True),
        "minVersion": P("str"),
        "generator": P("str"),
        "copyright": P("str"),
    },
    "accessor": {
        "bufferView": _id("bufferViews"),
        "byteOffset": P("int", lo=0, hi=MAX_INT),
        "componentType": P("int", True, enum=COMPONENT_TYPES),
        "normalized": P("bool"),
        "count": P("int", True, lo=1, hi=MAX_INT),
        "type": P("str", True, enum=ACCESSOR_TYPES),
        "max": _nums(1, n_max=16),
        "min": _nums(1, n_max=16),
        "sparse": P("obj", ref="sparse"),
        "name": P("str"),
    },
    "sparse": {
        "count": P("int", True, lo=1, hi=MAX_INT),
        "indices": P("obj", True, ref="sparseIndices"),
        "values": P("obj", True, ref="sparseValues"),
    },
    "sparseIndices": {
        "bufferView": _id("bufferViews", True),
        "byteOffset": P("int", lo=0, hi=MAX_INT),
        "componentType": P("int", True, enum=INDEX_COMPONENT_TYPES),
    },
    "sparseValues": {
        "bufferView": _id("bufferViews", True),
        "byteOffset": P("int", lo=0, hi=MAX_INT),
    },
    "buffer": {"uri": P("str"), "byteLength": P("int", True, lo=1, hi=MAX_INT), "name": P("str")},
    "bufferView": {
        "buffer": _id("buffers", True),
        "byteOffset": P("int", lo=0, hi=MAX_INT),
        "byteLength": P("int", True, lo=1, hi=MAX_INT),
        "byteStride": P("int", lo=4, hi=252, multiple_of=4),
        "target": P("int", enum=TARGETS),
        "name": P("str"),
    },
    "camera": {
        "type": P("str", True, enum=("perspective", "orthographic")),
        "perspective": P("any"),
        "orthographic": P("any"),
        "name": P("str"),
    },
    "image": {
        "uri": P("str"),
        "mimeType": P("str", enum=("image/jpeg", "image/png")),
        "bufferView": _id("bufferViews"),
        "name": P("str"),
    },
    "material": {
        "name": P("str"),
        "pbrMetallicRoughness": P("obj", ref="pbr"),
        "normalTexture": P("obj", ref="normalTexture"),
        "occlusionTexture": P("obj", ref="occlusionTexture"),
        "emissiveTexture": P("obj", ref="textureInfo"),
        "emissiveFactor": _nums(3, 0.0, 1.0),
        "alphaMode": P("str", enum=("OPAQUE", "MASK", "BLEND")),
        "alphaCutoff": P("num", lo=0.0),
        "doubleSided": P("bool"),
    },
    "pbr": {
        "baseColorFactor": _nums(4, 0.0, 1.0),
        "baseColorTexture": P("obj", ref="textureInfo"),
        "metallicFactor": P("num", lo=0.0, hi=1.0),
        "roughnessFactor": P("num", lo=0.0, hi=1.0),
        "metallicRoughnessTexture": P("obj", ref="textureInfo"),
    },
    "textureInfo": TEXTURE_INFO,
    "normalTexture": {**TEXTURE_INFO, "scale": P("num")},
    "occlusionTexture": {**TEXTURE_INFO, "strength": P("num", lo=0.0, hi=1.0)},
    "mesh": {
        "primitives": _list("primitive", required=True),
        "weights": P("arr", ref=P("num")),
        "name": P("str"),
    },
    "primitive": {
        "attributes": P("map", True, ref="accessors"),
        "indices": _id("accessors"),
        "material": _id("materials"),
        "mode": P("int", enum=MODES),
        "targets": P("arr", ref=P("map", ref="accessors"), n_min=1),
    },
    "node": {
        "camera": _id("cameras"),
        "children": P("arr", ref=_id("nodes"), n_min=1, unique=True),
        "skin": _id("skins"),
        "matrix": _nums(16),
        "mesh": _id("meshes"),
        "rotation": _nums(4, -1.0, 1.0),
        "scale": _nums(3),
        "translation": _nums(3),
        "weights": P("arr", ref=P("num"), n_min=1),
        "name": P("str"),
    },
    "sampler": {
        "magFilter": P("int", enum=MAG_FILTERS),
        "minFilter": P("int", enum=MIN_FILTERS),
        "wrapS": P("int", enum=WRAPS),
        "wrapT": P("int", enum=WRAPS),
        "name": P("str"),
    },
    "scene": {"nodes": P("arr", ref=_id("nodes"), n_min=1, unique=True), "name": P("str")},
    "texture": {"sampler": _id("samplers"), "source": _id("images"), "name": P("str")},
    # Extensions planetbake writes (others are only checked for being declared).
    **{name: module.SCHEMA for name, module in EXTENSIONS.items()},
    # the named object specs an extension's schema refers to (its nested objects)
    **{
        key: spec
        for module in EXTENSIONS.values()
        for key, spec in getattr(module, "SPECS", {}).items()
    },
}
ALWAYS_ALLOWED = ("extensions", "extras")
_TYPES: dict[str, type | tuple[type, ...]] = {
    "int": int,
    "num": (int, float),
    "str": str,
    "bool": bool,
    "obj": dict,
    "arr": list,
    "map": dict,
    "id": int,
}


def _type_ok(value, kind: str) -> bool:
    if kind == "any":
        return True
    if isinstance(value, bool) and kind not in ("bool",):
        return False
    if kind == "int" or kind == "id":
        return isinstance(value, int)  # 3.0 is not an index a reader can follow
    if kind == "num":  # 1e999 parses as infinity: no number a reader can use
        return isinstance(value, int) or (isinstance(value, float) and math.isfinite(value))
    return isinstance(value, _TYPES[kind])


class _Validator:
    def __init__(self, doc: dict):
        self.doc = doc
        self.out: list[tuple[str, str, str]] = []

    def problem(self, kind: str, pointer: str, message: str) -> None:
        self.out.append((kind, pointer, message))

    def value(self, value, p: P, pointer: str) -> None:
        if not _type_ok(value, p.kind):
            self.problem("schema", pointer, f"expected {p.kind_name()}, found {_show(value)}")
            return
        if p.enum and value not in p.enum:
            self.problem("schema", pointer, f"{_show(value)} is not one of {list(p.enum)}")
        if p.kind in ("int", "num"):
            if p.lo is not None and value < p.lo:
                self.problem("schema", pointer, f"{_show(value)} is below the minimum {p.lo}")
            if p.hi is not None and value > p.hi:
                self.problem("schema", pointer, f"{_show(value)} is above the maximum {p.hi}")
            if p.multiple_of and value % p.multiple_of:
                self.problem(
                    "schema", pointer, f"{_show(value)} is not a multiple of {p.multiple_of}"
                )
        elif p.kind == "id":
            items = self.doc.get(str(p.ref))
            if value < 0 or not isinstance(items, list) or value >= len(items):
                have = len(items) if isinstance(items, list) else 0
                self.problem(
                    "reference", pointer, f"refers to {p.ref}[{_show(value)}], but there are {have}"
                )
        elif p.kind == "arr":
            if len(value) < p.n_min or (p.n_max is not None and len(value) > p.n_max):
                want = f"{p.n_min}" if p.n_max == p.n_min else f"{p.n_min}..{p.n_max or 'any'}"
                self.problem("schema", pointer, f"has {len(value)} items, expected {want}")
            if p.unique and len({repr(v) for v in value}) != len(value):
                self.problem("schema", pointer, "items are not unique")
            if isinstance(p.ref, P):
                for i, item in enumerate(value):
                    self.value(item, p.ref, f"{pointer}/{i}")
        elif p.kind == "map":
            if not value:
                self.problem("schema", pointer, "is empty, expected at least one entry")
            for key, item in value.items():
                self.value(item, _id(str(p.ref)), f"{pointer}/{_escape(key)}")
        elif p.kind == "obj":
            self.object(value, str(p.ref), pointer)

    def object(self, obj: dict, spec_name: str, pointer: str) -> None:
        spec = SPECS[spec_name]
        for key, p in spec.items():
            if p.required and key not in obj:
                self.problem("schema", pointer or "/", f"required property '{key}' is missing")
        for key, value in obj.items():
            if key in spec:
                self.value(value, spec[key], f"{pointer}/{_escape(key)}")
            elif key not in ALWAYS_ALLOWED:
                self.problem("schema", f"{pointer}/{_escape(key)}", "unexpected property")
        extensions = obj.get("extensions")
        if extensions is not None:
            if not isinstance(extensions, dict):
                self.problem("schema", f"{pointer}/extensions", "expected object")
                return
            for name, ext in extensions.items():
                where = f"{pointer}/extensions/{_escape(name)}"
                if name in EXTENSIONS:
                    if isinstance(ext, dict):
                        self.object(ext, name, where)
                    else:
                        self.problem("schema", where, f"expected object, found {_show(ext)}")


def _arr(value) -> list:
    return value if isinstance(value, list) else []


def _escape(key: str) -> str:
    return str(key).replace("~", "~0").replace("/", "~1")


def _show(value) -> str:
    return clip(value, 40)


def _node_graph(doc: dict, v: _Validator) -> None:
    """Nodes form disjoint trees: one parent at most, no cycles, scene roots are roots."""
    nodes = doc.get("nodes")
    if not isinstance(nodes, list):
        return
    parent: dict[int, int] = {}
    for i, node in enumerate(nodes):
        children = node.get("children", []) if isinstance(node, dict) else []
        for child in children if isinstance(children, list) else []:
            if not isinstance(child, int):
                continue
            if child in parent:
                v.problem(
                    "schema",
                    f"/nodes/{i}/children",
                    f"node {child} already has parent {parent[child]}",
                )
            elif child == i:
                v.problem("schema", f"/nodes/{i}/children", "a node cannot be its own child")
            else:
                parent[child] = i
    # Each node has one parent at most, so following parents from every node once,
    # marking what is settled, finds every cycle in linear time.
    state: dict[int, int] = {}  # 1: on the current path, 2: settled
    for start in parent:
        path, cur = [], start
        while cur in parent and cur not in state:
            state[cur] = 1
            path.append(cur)
            cur = parent[cur]
        if state.get(cur) == 1:  # came back onto this path: a cycle from cur
            for node in path[path.index(cur) :]:
                v.problem("schema", f"/nodes/{node}", "is part of a cycle of children")
        for node in path:
            state[node] = 2
    for s, scene in enumerate(_arr(doc.get("scenes"))):
        for r in _arr(scene.get("nodes")) if isinstance(scene, dict) else []:
            if isinstance(r, int) and r in parent:
                v.problem(
                    "schema",
                    f"/scenes/{s}/nodes",
                    f"node {r} is a child of node {parent[r]}, not a root",
                )
    for i, node in enumerate(nodes):
        if (
            isinstance(node, dict)
            and "matrix" in node
            and any(k in node for k in ("translation", "rotation", "scale"))
        ):
            v.problem("schema", f"/nodes/{i}", "has both matrix and translation/rotation/scale")


def _dependencies(doc: dict, v: _Validator) -> None:
    """Cross-property rules of the schema (dependencies and oneOf)."""
    for i, acc in enumerate(_arr(doc.get("accessors"))):
        if isinstance(acc, dict) and "byteOffset" in acc and "bufferView" not in acc:
            v.problem("schema", f"/accessors/{i}/byteOffset", "requires bufferView")
        if isinstance(acc, dict) and ("min" in acc) != ("max" in acc):
            v.problem("schema", f"/accessors/{i}", "has only one of min and max")
    for i, img in enumerate(_arr(doc.get("images"))):
        if not isinstance(img, dict):
            continue
        if ("uri" in img) == ("bufferView" in img):
            v.problem("schema", f"/images/{i}", "needs exactly one of uri and bufferView")
        if "bufferView" in img and "mimeType" not in img:
            v.problem("schema", f"/images/{i}", "an image in a bufferView needs mimeType")


def validate(doc: dict) -> list[tuple[str, str, str]]:
    """(kind, JSON pointer, message) for every violation in ``doc``."""
    v = _Validator(doc)
    v.object(doc, "root", "")
    _node_graph(doc, v)
    _dependencies(doc, v)
    return v.out
