"""tiles.glb: the hex tiles (``scene.Tiles``) as one glTF mesh with their ids and
properties (EXT_mesh_features, EXT_structural_metadata).

One node (extras role "tiles") and one primitive: POSITION (float32), COLOR_0
(float32 linear RGB, the tile's colour on each of its vertices), _FEATURE_ID_0 (FLOAT:
the tile id of each vertex, exact below 2^24) and uint32 indices; no NORMAL, so a
client shades each triangle flat (glTF's rule without normals), which is how the
tiles look. A material of vertex colours, rough and not metallic. The property
table ``tiles`` has one row per tile id: ``id`` UINT32, ``altitude`` FLOAT32,
``land`` UINT8 (1 land, 0 sea) and, with a climate, ``biome`` an ENUM of valueType
UINT8 (the names of ``scene.Tiles.biome_names``).

The file is plain float glTF whatever the bake target (no quantisation or
compression: it is game data, not a render LOD), its two extensions declared in
extensionsUsed and never required, every buffer view at a multiple of 8 bytes and
both GLB chunks padded to 8 bytes (EXT_structural_metadata's rule).
"""

from __future__ import annotations

import json
import struct

import numpy as np

from ..parts import Parts
from ..scene import Role, Tiles
from .constants import (
    ARRAY_BUFFER,
    CHUNK_BIN,
    CHUNK_JSON,
    ELEMENT_ARRAY_BUFFER,
    FLOAT,
    GLB_MAGIC,
    ROLE_KEY,
    TRIANGLES,
    UNSIGNED_INT,
)
from .extensions import ext_mesh_features as features
from .extensions import ext_structural_metadata as metadata

ALIGN = 8  # buffer views and GLB chunks (EXT_structural_metadata)
CLASS = "tile"
TABLE = "tiles"
SCHEMA_ID = "planetbake_tiles"
BIOME_ENUM = "biome"


class _Views:
    """Buffer views at multiples of ALIGN bytes in buffer 0, kept as the arrays."""

    def __init__(self) -> None:
        self.chunks: list[bytes | memoryview] = []
        self.length = 0
        self.views: list[dict] = []

    def add(self, data: np.ndarray, target: int | None = None, stride: int | None = None) -> int:
        raw = np.ascontiguousarray(data).data.cast("B")
        view: dict = {"buffer": 0, "byteOffset": self.length, "byteLength": raw.nbytes}
        if stride is not None:
            view["byteStride"] = stride
        if target is not None:
            view["target"] = target
        self.chunks.append(raw)
        pad = (-raw.nbytes) % ALIGN
        if pad:
            self.chunks.append(b"\0" * pad)
        self.length += raw.nbytes + pad
        self.views.append(view)
        return len(self.views) - 1


def document(tiles: Tiles, asset: dict) -> tuple[dict, list[bytes | memoryview]]:
    """The glTF JSON (``buffers`` included) and the binary buffer's pieces of ``tiles``;
    ``asset``: the asset object (version, generator, extras)."""
    views = _Views()
    accessors: list[dict] = []

    def accessor(view: int, component: int, count: int, kind: str, **more: object) -> int:
        accessors.append(
            {"bufferView": view, "componentType": component, "count": count, "type": kind, **more}
        )
        return len(accessors) - 1

    n = int(tiles.positions.shape[0])
    pos = np.ascontiguousarray(tiles.positions, np.float32)
    position = accessor(
        views.add(pos, ARRAY_BUFFER, 12),
        FLOAT,
        n,
        "VEC3",
        min=[float(v) for v in pos.min(axis=0)],
        max=[float(v) for v in pos.max(axis=0)],
    )
    colors = np.ascontiguousarray(np.clip(tiles.colors, 0.0, 1.0), np.float32)[tiles.vertex_tile]
    color = accessor(views.add(colors, ARRAY_BUFFER, 12), FLOAT, n, "VEC3")
    ids = tiles.vertex_tile.astype(np.float32)
    feature = accessor(views.add(ids, ARRAY_BUFFER, 4), FLOAT, n, "SCALAR")
    tri = np.ascontiguousarray(tiles.triangles, np.uint32).reshape(-1)
    index = accessor(views.add(tri, ELEMENT_ARRAY_BUFFER), UNSIGNED_INT, int(tri.size), "SCALAR")

    count = tiles.tiling.count
    properties: dict = {
        "id": {"type": "SCALAR", "componentType": "UINT32", "required": True},
        "altitude": {"type": "SCALAR", "componentType": "FLOAT32", "required": True},
        "land": {"type": "SCALAR", "componentType": "UINT8", "required": True},
    }
    columns = {
        "id": np.arange(count, dtype="<u4"),
        "altitude": tiles.altitude.astype("<f4"),
        "land": tiles.land.astype("<u1"),
    }
    schema: dict = {"id": SCHEMA_ID, "classes": {CLASS: {"properties": properties}}}
    if tiles.biome is not None and tiles.biome_names is not None:
        properties["biome"] = {"type": "ENUM", "enumType": BIOME_ENUM, "required": True}
        values = [{"name": name, "value": i} for i, name in enumerate(tiles.biome_names)]
        schema["enums"] = {BIOME_ENUM: {"valueType": "UINT8", "values": values}}
        columns["biome"] = tiles.biome.astype("<u1")
    table = {
        "name": TABLE,
        "class": CLASS,
        "count": count,
        "properties": {name: {"values": views.add(col)} for name, col in columns.items()},
    }
    prim: dict = {
        "attributes": {
            "POSITION": position,
            "COLOR_0": color,
            features.attribute_name(0): feature,
        },
        "indices": index,
        "material": 0,
        "mode": TRIANGLES,
    }
    features.write(prim, 0, count, 0, TABLE)
    material = {
        "name": "tiles",
        "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0},
    }
    doc: dict = {
        "asset": asset,
        "extensionsUsed": [features.NAME, metadata.NAME],
        "extensions": {metadata.NAME: {"schema": schema, "propertyTables": [table]}},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "tiles", "mesh": 0, "extras": {ROLE_KEY: Role.TILES.value}}],
        "meshes": [{"name": "tiles", "primitives": [prim]}],
        "materials": [material],
        "accessors": accessors,
        "bufferViews": views.views,
        "buffers": [{"byteLength": views.length}],
    }
    return doc, views.chunks


def glb_parts(tiles: Tiles, asset: dict) -> Parts:
    """tiles.glb as Parts: header, the JSON chunk padded with spaces and the BIN chunk
    with zeros, both to 8 bytes."""
    doc, chunks = document(tiles, asset)
    size = doc["buffers"][0]["byteLength"]  # a multiple of 8: every view is padded
    js = json.dumps(doc, separators=(",", ":"), allow_nan=False, ensure_ascii=True).encode()
    js += b" " * ((-(len(js) + 20)) % ALIGN)  # both chunks' data at multiples of 8 in the file
    total = 12 + 8 + len(js) + 8 + size
    head = [
        struct.pack("<4sII", GLB_MAGIC, 2, total),
        struct.pack("<I4s", len(js), CHUNK_JSON),
        js,
        struct.pack("<I4s", size, CHUNK_BIN),
    ]
    return Parts([*head, *chunks])
