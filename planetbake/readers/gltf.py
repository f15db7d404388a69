"""A small glTF 2.0 reader: GLB containers, .gltf with file or data: buffers,
accessors as numpy arrays, and a scene as a flat list of draws.

Only what ``planetbake check`` and the preview need: triangle primitives with
POSITION, NORMAL and COLOR_0; materials (the Phong set from ``extras.phong``,
else derived from metallic-roughness); node transforms; ``MSFT_lod`` (draw a
chosen level) and ``EXT_mesh_gpu_instancing`` (per-instance TRANSLATION,
ROTATION, SCALE). Errors name the element as a JSON pointer.
"""

from __future__ import annotations

import base64
import json
import struct
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote

import numpy as np

GLB_MAGIC = b"glTF"
CHUNK_JSON = b"JSON"
CHUNK_BIN = b"BIN\0"
TRIANGLES = 4

COMPONENT_DTYPES = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}
TYPE_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# Normalized integers to float, glTF 2.0 section 3.11 (signed ones clamp at -1).
_NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}


class GltfError(ValueError):
    """A file that cannot be read as glTF; ``pointer`` names the element (JSON pointer)."""

    def __init__(self, message: str, pointer: str = ""):
        self.pointer = pointer
        self.detail = message
        super().__init__(f"{pointer}: {message}" if pointer else message)


@dataclass(frozen=True)
class GltfFile:
    """A glTF document with its buffers.

    name: the file name used in messages; buffers: one entry per ``doc["buffers"]``,
    None where the bytes could not be had; problems: (element, message) of
    container defects that still let the document be read (a truncated GLB,
    unpadded chunks, a missing .bin).
    """

    name: str
    doc: dict
    buffers: tuple[bytes | None, ...]
    problems: tuple[tuple[str, str], ...] = ()


def parse_glb(data: bytes) -> tuple[dict, bytes | None, list[tuple[str, str]]]:
    """(JSON document, BIN chunk or None, container problems) of GLB bytes.

    Raises GltfError when not even the JSON can be had; a truncated BIN chunk is
    returned cut short, with a problem naming it.
    """
    problems: list[tuple[str, str]] = []
    if len(data) < 12:
        raise GltfError(f"{len(data)} bytes, shorter than the 12-byte GLB header", "header")
    magic, version, length = struct.unpack_from("<4sII", data)
    if magic != GLB_MAGIC:
        raise GltfError(f"magic {magic!r}, expected {GLB_MAGIC!r}: not a GLB file", "header")
    if version != 2:
        raise GltfError(f"container version {version}, expected 2", "header")
    if length != len(data):
        what = "truncated" if length > len(data) else "trailing bytes"
        problems.append(("header", f"declares {length} bytes, the file has {len(data)} ({what})"))
    chunks: list[tuple[bytes, bytes]] = []
    offset = 12
    while offset + 8 <= len(data):
        size, kind = struct.unpack_from("<I4s", data, offset)
        name = f"chunk {len(chunks)} ({kind.decode('latin-1').rstrip(chr(0))})"
        available = len(data) - offset - 8
        if size > available:
            problems.append((name, f"declares {size} bytes, {available} remain (truncated)"))
        if size % 4:
            problems.append((name, f"length {size} is not a multiple of 4 (unpadded chunk)"))
        chunks.append((kind, data[offset + 8 : offset + 8 + size]))
        offset += 8 + size
    if offset < len(data) and len(data) - offset < 8:
        problems.append(("end", f"{len(data) - offset} stray bytes after the last chunk"))
    if not chunks or chunks[0][0] != CHUNK_JSON:
        raise GltfError("the first chunk is not JSON", "chunk 0")
    doc = parse_json(chunks[0][1], "chunk 0 (JSON)")
    binary = None
    if len(chunks) > 1 and chunks[1][0] == CHUNK_BIN:
        binary = chunks[1][1]
    return doc, binary, problems


def _reject_constant(name: str):
    raise ValueError(f"{name} is not valid JSON")


def parse_json(raw: bytes, element: str) -> dict:
    """The glTF JSON object in ``raw`` (UTF-8; NaN and Infinity rejected)."""
    try:
        doc = json.loads(raw.decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, ValueError) as exc:
        raise GltfError(f"does not parse as JSON: {exc}", element) from None
    if not isinstance(doc, dict):
        raise GltfError("the JSON is not an object", element)
    return doc


def _uri_bytes(uri: str, folder: Path, pointer: str) -> bytes:
    if uri.startswith("data:"):
        header, _, payload = uri.partition(",")
        if not header.endswith(";base64"):
            raise GltfError("data: URI is not base64", pointer)
        try:
            return base64.b64decode(payload, validate=True)
        except ValueError as exc:
            raise GltfError(f"data: URI does not decode: {exc}", pointer) from None
    rel = unquote(uri)
    if "://" in rel or rel.startswith("/") or ".." in Path(rel).parts:
        raise GltfError(f"URI {uri!r} is not a relative path inside the folder", pointer)
    path = folder / rel
    try:
        return path.read_bytes()
    except OSError:
        raise GltfError(f"URI {uri!r}: file {rel} is missing", pointer) from None


def load(path: str | Path, name: str | None = None) -> GltfFile:
    """Read a .glb, or a .gltf with its buffers (relative files or data: URIs)."""
    path = Path(path)
    name = name or path.name
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise GltfError(f"cannot be read: {exc.strerror}") from None
    problems: list[tuple[str, str]] = []
    if path.suffix.lower() == ".glb":
        doc, binary, problems = parse_glb(data)
    else:
        doc, binary = parse_json(data, "JSON"), None
    buffers: list[bytes | None] = []
    declared = doc.get("buffers", [])
    for i, buf in enumerate(declared if isinstance(declared, list) else []):
        pointer = f"/buffers/{i}"
        uri = buf.get("uri") if isinstance(buf, dict) else None
        if uri is None:
            if i == 0 and binary is not None:
                buffers.append(binary)
            else:
                buffers.append(None)
                problems.append((pointer, "has no uri and the file holds no BIN chunk for it"))
            continue
        try:
            buffers.append(_uri_bytes(str(uri), path.parent, pointer))
        except GltfError as exc:
            buffers.append(None)
            problems.append((exc.pointer, exc.detail))
    return GltfFile(name, doc, tuple(buffers), tuple(problems))


# --- accessors --------------------------------------------------------------------


def _get(doc: dict, key: str, index, pointer: str) -> dict:
    items = doc.get(key)
    if not isinstance(index, int) or not isinstance(items, list) or not 0 <= index < len(items):
        raise GltfError(f"refers to {key} {index!r}, which does not exist", pointer)
    item = items[index]
    if not isinstance(item, dict):
        raise GltfError("is not an object", f"/{key}/{index}")
    return item


def view_bytes(gf: GltfFile, index: int, pointer: str) -> bytes:
    """The bytes of buffer view ``index`` (checked against its buffer's length)."""
    view = _get(gf.doc, "bufferViews", index, pointer)
    vp = f"/bufferViews/{index}"
    buffer_index = view.get("buffer")
    _get(gf.doc, "buffers", buffer_index, vp)
    data = gf.buffers[buffer_index] if buffer_index < len(gf.buffers) else None
    if data is None:
        raise GltfError(f"buffer {buffer_index} is not available", vp)
    start, length = int(view.get("byteOffset", 0)), int(view.get("byteLength", 0))
    if start + length > len(data):
        raise GltfError(
            f"bytes {start}..{start + length} run past the end of buffer {buffer_index} "
            f"({len(data)} bytes)",
            vp,
        )
    return data[start : start + length]


def accessor_layout(doc: dict, index: int) -> tuple[np.dtype, int, int, int]:
    """(component dtype, components per element, element bytes, stride) of an accessor."""
    acc = _get(doc, "accessors", index, "/accessors")
    pointer = f"/accessors/{index}"
    dtype = COMPONENT_DTYPES.get(acc.get("componentType"))
    width = TYPE_WIDTHS.get(acc.get("type"))
    if dtype is None:
        raise GltfError(f"componentType {acc.get('componentType')!r} is not a glTF type", pointer)
    if width is None:
        raise GltfError(f"type {acc.get('type')!r} is not a glTF type", pointer)
    element = dtype.itemsize * width
    stride = element
    if "bufferView" in acc:
        view = _get(doc, "bufferViews", acc["bufferView"], pointer)
        stride = int(view.get("byteStride") or element)
    return dtype, width, element, stride


def _strided(raw: bytes, offset: int, count: int, dtype, width: int, stride: int) -> np.ndarray:
    arr = np.ndarray((count, width), dtype=dtype, buffer=raw, offset=offset,
                     strides=(stride, dtype.itemsize))  # fmt: skip
    return arr.copy()


def read_accessor(gf: GltfFile, index: int, *, normalize: bool = True) -> np.ndarray:
    """Accessor ``index`` as a (count, components) array of its component dtype.

    normalize: integer accessors flagged ``normalized`` come back as float32 in
    [0, 1] (unsigned) or [-1, 1] (signed). Sparse accessors are applied.
    """
    acc = _get(gf.doc, "accessors", index, "/accessors")
    pointer = f"/accessors/{index}"
    dtype, width, element, stride = accessor_layout(gf.doc, index)
    count = acc.get("count")
    if not isinstance(count, int) or count < 0:
        raise GltfError(f"count {count!r} is not a non-negative integer", pointer)
    if "bufferView" in acc:
        raw = view_bytes(gf, acc["bufferView"], pointer)
        offset = int(acc.get("byteOffset", 0))
        needed = offset + (stride * (count - 1) + element if count else 0)
        if needed > len(raw):
            raise GltfError(
                f"{count} elements from byte {offset} need {needed} bytes, "
                f"bufferView {acc['bufferView']} has {len(raw)}",
                pointer,
            )
        out = _strided(raw, offset, count, dtype, width, stride) if count else None
        if out is None:
            out = np.zeros((0, width), dtype)
    else:
        out = np.zeros((count, width), dtype)
    sparse = acc.get("sparse")
    if isinstance(sparse, dict):
        out = _apply_sparse(gf, sparse, out, dtype, width, f"{pointer}/sparse")
    if normalize and acc.get("normalized") and acc.get("componentType") in _NORMALIZE:
        out = np.maximum(out.astype(np.float32) / _NORMALIZE[acc["componentType"]], -1.0)
    out.setflags(write=False)
    return out


def _apply_sparse(gf, sparse: dict, base: np.ndarray, dtype, width: int, pointer: str):
    count = int(sparse.get("count", 0))
    idx_spec, val_spec = sparse.get("indices", {}), sparse.get("values", {})
    idx_dtype = COMPONENT_DTYPES.get(idx_spec.get("componentType"))
    if idx_dtype is None:
        raise GltfError("indices.componentType is not a glTF type", pointer)
    raw_i = view_bytes(gf, idx_spec.get("bufferView"), pointer + "/indices")
    raw_v = view_bytes(gf, val_spec.get("bufferView"), pointer + "/values")
    oi, ov = int(idx_spec.get("byteOffset", 0)), int(val_spec.get("byteOffset", 0))
    if oi + count * idx_dtype.itemsize > len(raw_i) or ov + count * width * dtype.itemsize > len(
        raw_v
    ):
        raise GltfError(f"{count} sparse elements run past their buffer views", pointer)
    rows = np.frombuffer(raw_i, idx_dtype, count, oi).astype(np.int64)
    values = np.frombuffer(raw_v, dtype, count * width, ov).reshape(count, width)
    if rows.size and (rows.min() < 0 or rows.max() >= len(base)):
        raise GltfError("a sparse index is outside the accessor", pointer + "/indices")
    out = base.copy()
    out[rows] = values
    return out


# --- materials --------------------------------------------------------------------


@dataclass(frozen=True)
class Phong:
    """A material as the preview draws it: linear RGB colours, Phong specular power.

    index: the glTF material index (None for glTF's default material).
    """

    name: str
    ambient: tuple[float, float, float] = (0.0, 0.0, 0.0)
    diffuse: tuple[float, float, float] = (1.0, 1.0, 1.0)
    specular: tuple[float, float, float] = (0.04, 0.04, 0.04)
    shininess: float = 16.0
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)
    opacity: float = 1.0
    blended: bool = False
    double_sided: bool = False
    index: int | None = None


def _rgb(value, default) -> tuple[float, float, float]:
    try:
        r, g, b = (float(x) for x in list(value)[:3])
    except (TypeError, ValueError):
        return default
    return (r, g, b)


def material(doc: dict, index: int | None) -> Phong:
    """The Phong parameters of material ``index``: ``extras.phong`` when written by
    planetbake, else derived from metallic-roughness (the inverse of the writer's
    mapping: n = 2 / roughness^4 - 2, Ks = 0.04 * specularColorFactor)."""
    if index is None:
        return Phong("default", specular=(0.04, 0.04, 0.04), shininess=2.0)
    m = _get(doc, "materials", index, "/materials")
    pbr = m.get("pbrMetallicRoughness") or {}
    ext = m.get("extensions") or {}
    base = pbr.get("baseColorFactor") or [1.0, 1.0, 1.0, 1.0]
    rough = float(pbr.get("roughnessFactor", 1.0))
    strength = float((ext.get("KHR_materials_emissive_strength") or {}).get("emissiveStrength", 1))
    spec_factor = (ext.get("KHR_materials_specular") or {}).get("specularColorFactor", [1, 1, 1])
    derived = {
        "diffuse": _rgb(base, (1.0, 1.0, 1.0)),
        "ambient": (0.0, 0.0, 0.0),
        "specular": tuple(0.04 * c for c in _rgb(spec_factor, (1.0, 1.0, 1.0))),
        "shininess": 2.0 / max(rough, 1e-3) ** 4 - 2.0,
        "emissive": tuple(c * strength for c in _rgb(m.get("emissiveFactor"), (0.0, 0.0, 0.0))),
        "opacity": float(base[3]) if len(base) > 3 else 1.0,
    }
    phong = (m.get("extras") or {}).get("phong")
    if isinstance(phong, dict):
        for key in ("ambient", "diffuse", "specular", "emissive"):
            if key in phong:
                derived[key] = _rgb(phong[key], derived[key])
        for key in ("shininess", "opacity"):
            if isinstance(phong.get(key), int | float):
                derived[key] = float(phong[key])
    return Phong(
        name=str(m.get("name", f"material {index}")),
        blended=m.get("alphaMode") == "BLEND",
        double_sided=bool(m.get("doubleSided", False)),
        index=index,
        **derived,  # type: ignore[arg-type]
    )


# --- nodes and draws --------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Instances:
    """EXT_mesh_gpu_instancing: per-instance transforms in the node's space.

    translation (k, 3), rotation (k, 4) xyzw unit quaternions, scale (k, 3); float32.
    """

    translation: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray

    @property
    def count(self) -> int:
        return int(self.translation.shape[0])

    def matrices(self) -> np.ndarray:
        """(k, 4, 4) float64 matrices T * R * S."""
        k = self.count
        out = np.zeros((k, 4, 4))
        out[:, :3, :3] = quat_matrices(self.rotation.astype(np.float64)) * self.scale[:, None, :]
        out[:, :3, 3] = self.translation
        out[:, 3, 3] = 1.0
        return out


@dataclass(frozen=True, eq=False)
class Draw:
    """One triangle primitive to draw, with everything needed to place and shade it.

    positions, normals (n, 3) float32 (normals None when absent); colors (n, 3)
    float32 linear RGB or None; indices (m, 3) uint32 or None (a soup);
    world: (4, 4) float64 node-to-scene matrix; instances: None or the node's
    EXT_mesh_gpu_instancing transforms (applied before ``world``).
    node: node index; pointer: the primitive's JSON pointer.
    """

    name: str
    node: int
    pointer: str
    positions: np.ndarray
    normals: np.ndarray | None
    colors: np.ndarray | None
    indices: np.ndarray | None
    material: Phong
    world: np.ndarray
    instances: Instances | None = None

    @property
    def face_count(self) -> int:
        if self.indices is None:
            return int(self.positions.shape[0]) // 3
        return int(self.indices.shape[0])

    def triangles(self) -> np.ndarray:
        """(m, 3, 3) float32 corners in the mesh's own space."""
        if self.indices is None:
            n = self.positions.shape[0] // 3 * 3
            return self.positions[:n].reshape(-1, 3, 3)
        return self.positions[self.indices]


def quat_matrices(q: np.ndarray) -> np.ndarray:
    """(k, 3, 3) rotation matrices of (k, 4) xyzw quaternions (normalised first)."""
    q = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-30)
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def local_matrix(node: dict) -> np.ndarray:
    """(4, 4) float64 local transform of a node: ``matrix`` (column-major) or T * R * S."""
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
    out = np.eye(4)
    rotation = np.asarray(node.get("rotation", [0, 0, 0, 1]), dtype=np.float64)
    scale = np.asarray(node.get("scale", [1, 1, 1]), dtype=np.float64)
    out[:3, :3] = quat_matrices(rotation[None])[0] * scale[None, :]
    out[:3, 3] = node.get("translation", [0, 0, 0])
    return out


def scene_roots(doc: dict) -> list[int]:
    """Root node indices of the default scene (``scene``, else scene 0)."""
    scenes = doc.get("scenes") or []
    if not scenes:
        return []
    chosen = doc.get("scene", 0)
    scene = scenes[chosen] if isinstance(chosen, int) and 0 <= chosen < len(scenes) else scenes[0]
    return [n for n in scene.get("nodes", []) if isinstance(n, int)]


def lod_ids(node: dict) -> list[int]:
    """The MSFT_lod alternates of a node (coarser first to coarsest), or []."""
    ids = ((node.get("extensions") or {}).get("MSFT_lod") or {}).get("ids") or []
    return [i for i in ids if isinstance(i, int)]


def lod_count(doc: dict) -> int:
    """How many LOD levels the default scene offers (1 without MSFT_lod)."""
    nodes = doc.get("nodes") or []
    counts = [1 + len(lod_ids(nodes[i])) for i in scene_roots(doc) if 0 <= i < len(nodes)]
    return max(counts, default=1)


def walk(doc: dict, lod: int = 0):
    """Yield (node index, world matrix, LOD level used) for every node drawn at ``lod``.

    A node with MSFT_lod is replaced by its alternate ``lod`` (clamped to its
    coarsest); the alternate keeps the place of the node it replaces.
    """
    nodes = doc.get("nodes") or []
    seen: set[int] = set()
    stack = [(i, np.eye(4)) for i in reversed(scene_roots(doc))]
    while stack:
        index, parent = stack.pop()
        if not 0 <= index < len(nodes) or index in seen:
            continue  # a dangling reference or a cycle: reported by the schema check
        seen.add(index)
        node = nodes[index]
        alternates = lod_ids(node)
        used = 0
        if lod > 0 and alternates:
            used = min(lod, len(alternates))
            alt = alternates[used - 1]
            if 0 <= alt < len(nodes):
                index, node = alt, nodes[alt]
        world = parent @ local_matrix(node)
        yield index, world, used
        for child in reversed(node.get("children", [])):
            stack.append((child, world))


def instances(gf: GltfFile, node_index: int) -> Instances | None:
    """The node's EXT_mesh_gpu_instancing transforms, or None."""
    node = gf.doc["nodes"][node_index]
    ext = (node.get("extensions") or {}).get("EXT_mesh_gpu_instancing")
    if not isinstance(ext, dict):
        return None
    attrs = ext.get("attributes") or {}
    pointer = f"/nodes/{node_index}/extensions/EXT_mesh_gpu_instancing/attributes"
    arrays = {}
    for key, width in (("TRANSLATION", 3), ("ROTATION", 4), ("SCALE", 3)):
        if key in attrs:
            a = read_accessor(gf, attrs[key]).astype(np.float32)
            if a.shape[1] != width:
                raise GltfError(f"{key} has {a.shape[1]} components, expected {width}", pointer)
            arrays[key] = a
    counts = {len(a) for a in arrays.values()}
    if len(counts) != 1:
        raise GltfError(f"attributes have different counts {sorted(counts)}", pointer)
    (k,) = counts
    if "ROTATION" not in arrays:
        arrays["ROTATION"] = np.tile(np.array([0, 0, 0, 1], np.float32), (k, 1))
    for key, value in (("TRANSLATION", 0.0), ("SCALE", 1.0)):
        arrays.setdefault(key, np.full((k, 3), value, np.float32))
    return Instances(arrays["TRANSLATION"], arrays["ROTATION"], arrays["SCALE"])


def primitive_arrays(gf: GltfFile, mesh_index: int, prim_index: int) -> dict:
    """POSITION, NORMAL, COLOR_0 (rgb) and indices (m, 3) of a primitive; raises GltfError."""
    pointer = f"/meshes/{mesh_index}/primitives/{prim_index}"
    prim = gf.doc["meshes"][mesh_index]["primitives"][prim_index]
    attrs = prim.get("attributes") or {}
    if "POSITION" not in attrs:
        raise GltfError("has no POSITION attribute", pointer + "/attributes")
    out: dict = {"positions": read_accessor(gf, attrs["POSITION"]).astype(np.float32)}
    out["normals"] = None
    if "NORMAL" in attrs:
        out["normals"] = read_accessor(gf, attrs["NORMAL"]).astype(np.float32)
    out["colors"] = None
    if "COLOR_0" in attrs:
        out["colors"] = np.ascontiguousarray(read_accessor(gf, attrs["COLOR_0"])[:, :3],
                                             dtype=np.float32)  # fmt: skip
    out["indices"] = None
    if "indices" in prim:
        flat = read_accessor(gf, prim["indices"], normalize=False).reshape(-1)
        out["indices"] = flat[: flat.size // 3 * 3].astype(np.uint32).reshape(-1, 3)
    return out


def draws(gf: GltfFile, lod: int = 0) -> list[Draw]:
    """Every triangle primitive of the default scene at level ``lod``, in node order.

    Raises GltfError on the first primitive that cannot be read.
    """
    out: list[Draw] = []
    doc = gf.doc
    for index, world, _ in walk(doc, lod):
        node = doc["nodes"][index]
        if "mesh" not in node:
            continue
        mesh_index = node["mesh"]
        mesh = _get(doc, "meshes", mesh_index, f"/nodes/{index}/mesh")
        inst = instances(gf, index)
        for p, prim in enumerate(mesh.get("primitives", [])):
            if prim.get("mode", TRIANGLES) != TRIANGLES:
                continue
            arrays = primitive_arrays(gf, mesh_index, p)
            out.append(
                Draw(
                    name=str(node.get("name", f"node {index}")),
                    node=index,
                    pointer=f"/meshes/{mesh_index}/primitives/{p}",
                    material=material(doc, prim.get("material")),
                    world=world,
                    instances=inst,
                    **arrays,
                )
            )
    return out


def transform_points(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(n, 3) float64 points ``points`` (n, 3) under the (4, 4) ``matrix``."""
    p = np.asarray(points, dtype=np.float64)
    return p @ matrix[:3, :3].T + matrix[:3, 3]
