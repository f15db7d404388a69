"""glTF 2.0 writer: .glb, or .gltf + .bin (registered as writers "glb" and "gltf").

What the Khronos validator and engines expect (../shared/INTEROP.md): exact
POSITION min/max from the float32 data written, unit NORMAL always, linear
COLOR_0 as float VEC3, uint16 indices below 65,536 vertices, 4-byte aligned
views with targets. LOD chains follow the target's ``gltf_lods`` layout
(``LOD_LAYOUTS``: MSFT_lod with the coarser nodes out of ``scene.nodes``, the
same under a ``<name>`` parent for Unity, or plain ``<name>_LOD<n>`` children
for Godot), every level node recording its level in ``extras`` (``LOD_KEY``).
No extension is required. Output is deterministic: keys in a fixed order, no
timestamps.

That is the ``generic`` target. The writer reads ``scene.target`` for the
rest: 16-bit colours (``colors``), KHR_mesh_quantization (``positions``,
``normals``), snorm16 instance rotations (``instance_transforms``) and
EXT_meshopt_compression (``compression``), the two extensions then required;
the encodings are gltf/encode.py's.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import __version__
from ..geometry.mesh import TriMesh
from ..geometry.quaternions import unit_quaternions
from ..materials import Material, emissive_split, roughness, specular_color_factor
from ..parts import Parts
from ..scene import MeshNode, Role, Scene
from . import colliders, encode
from .constants import (
    ARRAY_BUFFER,
    BIOME_ATTRIBUTE,
    BIOMES_KEY,
    BYTE,
    ELEMENT_ARRAY_BUFFER,
    FLOAT,
    FLOW_ATTRIBUTE,
    LINEAR,
    LINEAR_MIPMAP_LINEAR,
    LOD_KEY,
    REPEAT,
    ROLE_KEY,
    SHORT,
    TRIANGLES,
    UNSIGNED_BYTE,
    UNSIGNED_INT,
    UNSIGNED_SHORT,
)
from .extensions import (
    emissive_strength,
    gpu_instancing,
    msft_lod,
    node_visibility,
    specular,
)
from .extensions import ext_meshopt_compression as meshopt_ext
from .extensions import khr_mesh_quantization as quantization


class _Buffer:
    """Accumulates 4-byte aligned buffer views and their accessors.

    The views are kept as memoryviews of the arrays themselves, not copies,
    and a glb is those views in order (``Parts``): its bytes are joined only
    where a caller asks for bytes (a level-8 planet is about 190 MB, and every
    copy of it costs a tenth of a second or more).
    compress: views given a meshopt ``mode`` are stored compressed in buffer 0,
    their plain form's place in the fallback buffer 1 (``fallback`` bytes long;
    EXT_meshopt_compression).
    """

    def __init__(self, compress: bool = False) -> None:
        self.chunks: list[bytes | memoryview] = []
        self.length = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []
        self.compress = compress
        self.fallback = 0

    def _append(self, raw: bytes | memoryview) -> int:
        """Put ``raw`` in buffer 0 (padded to 4 bytes); its offset."""
        size = raw.nbytes if isinstance(raw, memoryview) else len(raw)
        offset = self.length
        pad = (-size) % 4
        self.chunks.append(raw)
        if pad:
            self.chunks.append(b"\0" * pad)
        self.length += size + pad
        return offset

    def view(self, raw: bytes | memoryview, target: int | None = None) -> int:
        """Append ``raw`` as a new buffer view (padded to 4 bytes); its index."""
        size = raw.nbytes if isinstance(raw, memoryview) else len(raw)
        view = {"buffer": 0, "byteOffset": self._append(raw), "byteLength": size}
        if target is not None:
            view["target"] = target
        self.views.append(view)
        return len(self.views) - 1

    def packed(
        self,
        rows: np.ndarray,
        target: int | None,
        mode: str,
        filt: str = "NONE",
        stream: bytes | None = None,
    ) -> int:
        """Append (count, ...) ``rows`` as a view with a row stride (vertex data and
        instance attributes padded to 4-byte rows; flat indices), compressed in
        ``mode`` when the buffer compresses (``stream``: the rows' compressed
        bytes, when already made); its index."""
        rows = np.ascontiguousarray(rows)
        count = int(rows.shape[0])
        stride = rows.nbytes // max(count, 1)
        if not self.compress:
            index = self.view(rows.data.cast("B"), target)
            if mode == "ATTRIBUTES":
                self.views[index]["byteStride"] = stride
            return index
        if stream is None:
            stream = meshopt_ext.encode(rows, mode)
        size = count * stride
        view: dict = {"buffer": 1, "byteOffset": self.fallback, "byteLength": size}
        if mode == "ATTRIBUTES":
            view["byteStride"] = stride
        if target is not None:
            view["target"] = target
        ext: dict = {
            "buffer": 0,
            "byteOffset": self._append(stream),
            "byteLength": len(stream),
            "byteStride": stride,
            "mode": mode,
            "count": count,
        }
        if filt != "NONE":
            ext["filter"] = filt
        view["extensions"] = {meshopt_ext.NAME: ext}
        self.fallback += size + (-size) % 4
        self.views.append(view)
        return len(self.views) - 1

    def add(self, data: np.ndarray, *, target: int | None, accessor: dict) -> int:
        """Append ``data`` as a view with one accessor; the accessor's index."""
        raw = np.ascontiguousarray(data).data.cast("B")
        self.accessors.append({"bufferView": self.view(raw, target), **accessor})
        return len(self.accessors) - 1

    def add_rows(
        self,
        rows: np.ndarray,
        accessor: dict,
        *,
        target: int | None,
        mode: str,
        filt: str = "NONE",
        stream: bytes | None = None,
    ) -> int:
        """Append ``rows`` (packed) with one accessor reading them; its index."""
        view = self.packed(rows, target, mode, filt, stream)
        self.accessors.append({"bufferView": view, **accessor})
        return len(self.accessors) - 1


@dataclass(frozen=True)
class _Encoding:
    """The target's attribute encodings for one file (scene.target's record) and
    the planet radius the position tolerance is measured in."""

    positions: bool  # int16 on a grid, the node's scale dequantising
    normals: bool  # snorm8
    colors: bool  # unorm16 (COLOR_BITS significant)
    instances: bool  # snorm16 rotation; translation and scale float (filtered)
    compress: bool  # EXT_meshopt_compression, welded and reordered
    radius: float

    @classmethod
    def of(cls, scene: Scene) -> _Encoding:
        t = scene.target
        return cls(
            positions=t.positions == "int16",
            normals=t.normals == "snorm8",
            colors=t.colors == "unorm16",
            instances=t.instance_transforms == "quantized",
            compress=t.compression == "meshopt",
            radius=_radius(scene),
        )

    @property
    def plain(self) -> bool:
        """True when nothing is quantised or compressed (the generic writer path)."""
        return not (self.positions or self.normals or self.colors or self.compress)


def _radius(scene: Scene) -> float:
    """The planet radius the bake was made with (its metadata), else the largest
    coordinate of the scene's meshes (a scene made by hand)."""
    planet = (scene.metadata.get("preset") or {}).get("planet") or {}
    radius = planet.get("radius") if isinstance(planet, dict) else None
    if isinstance(radius, int | float) and radius > 0:
        return float(radius)
    meshes = [m for n in scene.nodes for m in n.chain]
    meshes += [p.mesh for inst in scene.instancers for p in inst.prototypes]
    return max((_extent(m) for m in meshes), default=1.0) or 1.0


def _extent(mesh: TriMesh) -> float:
    """The largest |coordinate| of a mesh's positions (0 for an empty one)."""
    low, high = mesh.bounds
    return max((abs(v) for v in (*low, *high)), default=0.0)


def _vec3(buf: _Buffer, a: np.ndarray) -> int:
    a = np.ascontiguousarray(a, dtype=np.float32)
    acc: dict = {"componentType": FLOAT, "count": int(a.shape[0]), "type": "VEC3"}
    return buf.add(a, target=ARRAY_BUFFER, accessor=acc)


# The biome index of each vertex (TriMesh.biome): an application attribute, one
# unsigned byte per vertex in a 4-byte row (vertex attributes must be 4-byte
# aligned, and unsigned int is not allowed for them); the names are in the mesh's
# extras (BIOMES_KEY).
BIOME_ACCESSOR = {"componentType": UNSIGNED_BYTE, "type": "SCALAR"}


def _biome_rows(biome: np.ndarray) -> np.ndarray:
    """(n,) uint8 -> (n, 4) uint8 rows, the index first, three zero bytes of padding."""
    rows = np.zeros((biome.shape[0], 4), np.uint8)
    rows[:, 0] = biome
    return rows


def _primitive(
    buf: _Buffer,
    mesh: TriMesh,
    material: int,
    enc: _Encoding | None = None,
    step: float | None = None,
) -> dict:
    """The glTF primitive of ``mesh``; with an encoding that quantises or
    compresses, its attributes encoded (``step``: the position grid step)."""
    if enc is not None and not enc.plain:
        return _compact_primitive(buf, mesh, material, enc, step)
    position = _vec3(buf, mesh.positions)
    low, high = mesh.bounds  # the exact float32 extremes, as the validator checks
    buf.accessors[position].update({"min": list(low), "max": list(high)})
    attributes = {"POSITION": position, "NORMAL": _vec3(buf, mesh.normals)}
    if mesh.colors is not None:
        attributes["COLOR_0"] = _vec3(buf, mesh.colors)
    if mesh.uvs is not None:
        uv = np.ascontiguousarray(mesh.uvs, dtype=np.float32)
        attributes["TEXCOORD_0"] = buf.add(
            uv,
            target=ARRAY_BUFFER,
            accessor={"componentType": FLOAT, "count": int(uv.shape[0]), "type": "VEC2"},
        )
    if mesh.biome is not None:
        attributes[BIOME_ATTRIBUTE] = buf.add_rows(
            _biome_rows(mesh.biome),
            {**BIOME_ACCESSOR, "count": mesh.vertex_count},
            target=ARRAY_BUFFER,
            mode="ATTRIBUTES",
        )
    if mesh.flow is not None:
        flow = np.ascontiguousarray(mesh.flow, np.float32)
        attributes[FLOW_ATTRIBUTE] = buf.add(
            flow,
            target=ARRAY_BUFFER,
            accessor={"componentType": FLOAT, "count": int(flow.shape[0]), "type": "SCALAR"},
        )
    prim: dict = {"attributes": attributes}
    if mesh.indices is not None:
        idx, accessor = encode.index_array(mesh.indices, mesh.vertex_count)
        prim["indices"] = buf.add(idx, target=ELEMENT_ARRAY_BUFFER, accessor=accessor)
    prim["material"] = material
    prim["mode"] = TRIANGLES
    return prim


def _compact_primitive(
    buf: _Buffer, mesh: TriMesh, material: int, enc: _Encoding, step: float | None
) -> dict:
    """A primitive with the target's encodings (gltf/encode.py). Compressed, the
    corners are welded on their encoded bytes (a flat-shaded soup becomes
    indexed where corners repeat) and put in meshoptimizer's vertex-cache and
    vertex-fetch order before the codec sees them."""
    columns: dict[str, tuple[np.ndarray, dict, str]] = {}  # semantic -> rows, accessor, filter
    if enc.positions:
        assert step is not None
        rows: np.ndarray = encode.quantize_positions(mesh.positions, step)
        columns["POSITION"] = (rows, {"componentType": SHORT, "type": "VEC3"}, "NONE")
    else:
        rows = np.ascontiguousarray(mesh.positions, np.float32)
        columns["POSITION"] = (rows, {"componentType": FLOAT, "type": "VEC3"}, "NONE")
    if enc.normals and enc.compress:
        rows, filt = meshopt_ext.octahedral(mesh.normals), "OCTAHEDRAL"
        columns["NORMAL"] = (
            rows,
            {"componentType": BYTE, "normalized": True, "type": "VEC3"},
            filt,
        )
    elif enc.normals:
        rows = encode.snorm8_normals(mesh.normals)
        columns["NORMAL"] = (
            rows,
            {"componentType": BYTE, "normalized": True, "type": "VEC3"},
            "NONE",
        )
    else:
        rows = np.ascontiguousarray(mesh.normals, np.float32)
        columns["NORMAL"] = (rows, {"componentType": FLOAT, "type": "VEC3"}, "NONE")
    if mesh.colors is not None and enc.colors:
        rows = encode.pad4(encode.unorm16_colors(mesh.colors, encode.COLOR_BITS))
        acc = {"componentType": UNSIGNED_SHORT, "normalized": True, "type": "VEC3"}
        columns["COLOR_0"] = (rows, acc, "NONE")
    elif mesh.colors is not None:
        rows = np.ascontiguousarray(mesh.colors, np.float32)
        columns["COLOR_0"] = (rows, {"componentType": FLOAT, "type": "VEC3"}, "NONE")
    if mesh.uvs is not None:
        rows = np.ascontiguousarray(mesh.uvs, np.float32)
        columns["TEXCOORD_0"] = (rows, {"componentType": FLOAT, "type": "VEC2"}, "NONE")
    if mesh.biome is not None:
        columns[BIOME_ATTRIBUTE] = (_biome_rows(mesh.biome), dict(BIOME_ACCESSOR), "NONE")
    if mesh.flow is not None:
        rows = np.ascontiguousarray(mesh.flow, np.float32).reshape(-1, 1)
        columns[FLOW_ATTRIBUTE] = (rows, {"componentType": FLOAT, "type": "SCALAR"}, "NONE")

    indices = None if mesh.indices is None else mesh.indices.reshape(-1).astype(np.uint32)
    streams: dict[str, bytes | None] = dict.fromkeys([*columns, "indices"])
    if enc.compress and mesh.vertex_count:
        columns, indices, streams = _smallest_layout(columns, indices)
    attributes: dict = {}
    for semantic, (rows, acc, filt) in columns.items():
        count = int(rows.shape[0])
        attributes[semantic] = buf.add_rows(
            rows,
            {**acc, "count": count},
            target=ARRAY_BUFFER,
            mode="ATTRIBUTES",
            filt=filt,
            stream=streams[semantic],
        )
    position = buf.accessors[attributes["POSITION"]]
    pos = columns["POSITION"][0][:, :3]
    if len(pos):
        if pos.dtype == np.float32:
            low, high = pos.min(axis=0), pos.max(axis=0)
            position.update({"min": [float(v) for v in low], "max": [float(v) for v in high]})
        else:
            position.update({"min": pos.min(axis=0).tolist(), "max": pos.max(axis=0).tolist()})
    prim: dict = {"attributes": attributes}
    if indices is not None:
        small = int(columns["POSITION"][0].shape[0]) < 65536
        idx = indices.astype(np.uint16 if small else np.uint32)
        acc = {
            "componentType": UNSIGNED_SHORT if small else UNSIGNED_INT,
            "count": int(idx.shape[0]),
            "type": "SCALAR",
        }
        prim["indices"] = buf.add_rows(
            idx, acc, target=ELEMENT_ARRAY_BUFFER, mode="TRIANGLES", stream=streams["indices"]
        )
    prim["material"] = material
    prim["mode"] = TRIANGLES
    return prim


def _smallest_layout(
    columns: dict, indices: np.ndarray | None
) -> tuple[dict, np.ndarray | None, dict]:
    """The compressed layout of a primitive's encoded ``columns`` (semantic ->
    (rows, accessor, filter)) that makes the fewest bytes: indexed (corners welded
    on their encoded bytes, vertex-cache and vertex-fetch order) or, for a soup,
    the soup as generated (a flat-shaded mesh repeats few corners, and the
    generator's order is already coherent, so its index buffer can cost more
    than welding saves). Returns (columns, indices or None, semantic ->
    compressed stream, "indices" included)."""
    first, inverse = encode.weld_rows(*(c[0] for c in columns.values()))
    welded = inverse if indices is None else inverse[indices]
    order, source = encode.reorder(welded, first)
    small = source.size < 65536
    best = {k: (rows[source], a, f) for k, (rows, a, f) in columns.items()}
    best_idx = order.astype(np.uint16 if small else np.uint32)
    streams = {k: meshopt_ext.encode(v[0], "ATTRIBUTES") for k, v in best.items()}
    streams["indices"] = meshopt_ext.encode(best_idx, "TRIANGLES")
    if indices is None:
        soup = {k: meshopt_ext.encode(v[0], "ATTRIBUTES") for k, v in columns.items()}
        if sum(map(len, soup.values())) < sum(map(len, streams.values())):
            return columns, None, {**soup, "indices": None}
    return best, order, streams


def material_json(m: Material, texture: int | None = None) -> tuple[dict, list[str]]:
    """The glTF material for a Phong Material, and the extensions it uses.

    texture: index of the glTF texture for ``m.texture`` (sampled by TEXCOORD_0).
    """
    base = [*m.diffuse, m.opacity]
    pbr: dict = {"baseColorFactor": [float(c) for c in base]}
    if texture is not None:
        pbr["baseColorTexture"] = {"index": texture, "texCoord": 0}
    pbr["metallicFactor"] = 0.0
    pbr["roughnessFactor"] = roughness(m.shininess)
    out: dict = {"name": m.name, "pbrMetallicRoughness": pbr}
    used: list[str] = []
    extensions: dict = {}
    spec = specular.write(specular_color_factor(m.specular))
    if spec is not None:
        extensions[specular.NAME] = spec
        used.append(specular.NAME)
    factor, strength = emissive_split(m.emissive)
    if any(factor):
        out["emissiveFactor"] = factor
    emission = emissive_strength.write(strength)
    if emission is not None:
        extensions[emissive_strength.NAME] = emission
        used.append(emissive_strength.NAME)
    if extensions:
        out["extensions"] = extensions
    if m.blended:
        out["alphaMode"] = "BLEND"
    out["extras"] = {
        "phong": {
            "ambient": list(m.ambient),
            "diffuse": list(m.diffuse),
            "specular": list(m.specular),
            "shininess": m.shininess,
            "emissive": list(m.emissive),
            "opacity": m.opacity,
            "vertexColors": m.vertex_colors,
        }
    }
    return out, used


def _materials(scene: Scene, buf: _Buffer) -> tuple[dict, set[str], dict[str, int]]:
    """glTF materials, images, textures and samplers for the materials meshes use.

    glTF has no material inheritance: every instance is its own flattened
    material, and materials whose glTF form is identical (but for the name)
    are written once. Images are embedded in the buffer, each once.
    """
    out: dict = {"materials": [], "images": [], "textures": [], "samplers": []}
    used: set[str] = set()
    index_of: dict[str, int] = {}
    by_form: dict[str, int] = {}
    image_of: dict[bytes, int] = {}
    prototypes = [p for inst in scene.instancers for p in inst.prototypes]
    for name in dict.fromkeys(n.material for n in (*scene.nodes, *prototypes)):
        m = scene.materials[name]
        texture = None
        if m.texture is not None:
            if m.texture.data not in image_of:
                view = buf.view(m.texture.data)
                out["images"].append(
                    {"name": m.texture.name, "bufferView": view, "mimeType": m.texture.mime}
                )
                image_of[m.texture.data] = len(out["images"]) - 1
            if not out["samplers"]:
                out["samplers"].append(
                    {
                        "magFilter": LINEAR,
                        "minFilter": LINEAR_MIPMAP_LINEAR,
                        "wrapS": REPEAT,
                        "wrapT": REPEAT,
                    }
                )
            source = {"sampler": 0, "source": image_of[m.texture.data]}
            if source not in out["textures"]:
                out["textures"].append(source)
            texture = out["textures"].index(source)
        mj, ext = material_json(m, texture)
        form = json.dumps({k: v for k, v in mj.items() if k != "name"}, sort_keys=True)
        if form not in by_form:
            by_form[form] = len(out["materials"])
            out["materials"].append(mj)
            used.update(ext)
        index_of[name] = by_form[form]
    return {k: v for k, v in out.items() if v}, used, index_of


def document(scene: Scene) -> tuple[dict, list[bytes | memoryview]]:
    """The glTF JSON (without ``buffers``) and the binary buffer of ``scene``,
    as the pieces to join (4-byte aligned)."""
    enc = _Encoding.of(scene)
    buf = _Buffer(compress=enc.compress)
    material_parts, used, material_index = _materials(scene, buf)

    meshes: list[dict] = []
    nodes: list[dict] = []
    roots: list[int] = []
    layout = LOD_LAYOUTS[scene.target.gltf_lods].build
    steps: dict[str, float | None] = {}  # each body's dequantising step (colliders.write)
    for node in scene.nodes:
        chain = node.chain
        # One grid for the whole chain: every level's node dequantises alike.
        step = steps[node.name] = _chain_step(enc, chain)
        mesh_ids = []
        for i, mesh in enumerate(chain):
            suffix = f"_LOD{i}" if node.lods else ""
            prim = _primitive(buf, mesh, material_index[node.material], enc, step)
            entry: dict = {"name": node.name + suffix, "primitives": [prim]}
            if mesh.biome is not None and scene.biomes is not None:
                entry["extras"] = {BIOMES_KEY: list(scene.biomes.names)}
            meshes.append(entry)
            mesh_ids.append(len(meshes) - 1)
        if node.lods:
            roots.append(layout(node, mesh_ids, step, nodes, used))
        else:
            top: dict = {"name": node.name, "mesh": mesh_ids[0], "extras": _role(node.role)}
            _dequantize(top, step)
            roots.append(len(nodes))
            nodes.append(top)

    exact = colliders.body_names(scene)  # prototypes whose first instance is named after them
    for inst in scene.instancers:
        roots.append(len(nodes))
        parent: dict = {"name": inst.name, "children": [], "extras": _role(inst.role)}
        nodes.append(parent)
        for k, proto in enumerate(inst.prototypes):
            sel = np.nonzero(inst.proto_indices == k)[0]
            if sel.size == 0:
                continue
            # Half the tolerance for the mesh, half for the instance translations.
            step = steps[proto.name] = _chain_step(enc, (proto.mesh,), share=0.5)
            prim = _primitive(buf, proto.mesh, material_index[proto.material], enc, step)
            meshes.append({"name": proto.name, "primitives": [prim]})
            mesh_id = len(meshes) - 1
            if scene.instancing == "gpu":
                parent["children"].append(len(nodes))
                name = f"{inst.name}_{proto.name}"
                nodes.append(_gpu_instances(buf, name, mesh_id, inst, sel, enc, step))
                used.add(gpu_instancing.NAME)
            else:
                first = len(nodes)
                nodes.extend(
                    _plain_instances(proto.name, mesh_id, inst, sel, step, proto.name in exact)
                )
                parent["children"].extend(range(first, len(nodes)))

    drawn = len(meshes)  # the collider meshes below are plain float32 whatever the target
    colliders.write(scene, buf, nodes, meshes, roots, steps)  # never drawn (role collider)
    doc: dict = {
        "asset": {
            "version": "2.0",
            "generator": f"planetbake {__version__}",
            "extras": scene.metadata,
        },
    }
    required = set()
    if (enc.positions or enc.normals) and drawn:
        required.add(quantization.NAME)
    if any(meshopt_ext.view_extension(v) for v in buf.views):
        required.add(meshopt_ext.NAME)
    used |= required
    if used:
        doc["extensionsUsed"] = sorted(used)
    if required:
        doc["extensionsRequired"] = sorted(required)
    if buf.fallback:
        # The plain form of the compressed views has no bytes of its own (to_glb
        # and to_gltf put buffer 0 before it).
        fallback = {
            "byteLength": buf.fallback,
            "extensions": {meshopt_ext.NAME: {"fallback": True}},
        }
        doc["buffers"] = [{}, fallback]
    doc.update(
        {
            "scene": 0,
            "scenes": [{"name": scene.name, "nodes": roots}],
            "nodes": nodes,
            "meshes": meshes,
            **material_parts,
            "accessors": buf.accessors,
            "bufferViews": buf.views,
        }
    )
    return doc, buf.chunks


def _role(role: Role) -> dict:
    """The node ``extras`` recording ``role`` (README: "Roles in the files")."""
    return {ROLE_KEY: role.value}


def _level(node: MeshNode, level: int, mesh: int, step: float | None) -> dict:
    """The node drawing LOD ``level`` of ``node``, named ``<name>_LOD<level>``, with its
    role and level recorded (and the scale dequantising a quantised mesh)."""
    out = {
        "name": f"{node.name}_LOD{level}",
        "mesh": mesh,
        "extras": {**_role(node.role), LOD_KEY: level},
    }
    _dequantize(out, step)
    return out


def _msft_lod(
    node: MeshNode, mesh_ids: list[int], step: float | None, nodes: list[dict], used: set[str]
) -> int:
    """``msft_lod``: the node draws LOD0 itself and switches to alternates LOD1, LOD2,
    ... kept out of the scene (MSFT_lod); the scene node's index."""
    top: dict = {"name": node.name, "mesh": mesh_ids[0], "extras": {**_role(node.role), LOD_KEY: 0}}
    _dequantize(top, step)
    index = len(nodes)
    nodes.append(top)
    _alternates(top, node, mesh_ids, step, nodes, used)
    return index


def _alternates(
    top: dict,
    node: MeshNode,
    mesh_ids: list[int],
    step: float | None,
    nodes: list[dict],
    used: set[str],
) -> None:
    """Append LOD1, LOD2, ... of ``node`` as level nodes outside the scene and make
    ``top`` switch to them through MSFT_lod (with the node's coverage hints)."""
    alternates = []
    for level, mesh in enumerate(mesh_ids[1:], start=1):
        alternates.append(len(nodes))
        nodes.append(_level(node, level, mesh, step))
    msft_lod.write(top, alternates, node.coverage)
    used.add(msft_lod.NAME)


def _msft_lod_named(
    node: MeshNode, mesh_ids: list[int], step: float | None, nodes: list[dict], used: set[str]
) -> int:
    """``msft_lod+names``: a mesh-less ``<name>`` whose one child ``<name>_LOD0`` draws
    LOD0, switching through MSFT_lod to ``<name>_LOD1``, ... kept out of the scene.

    UnityGLTF's MSFT_lod import puts the LODGroup on ``<name>``, takes LOD0's
    renderers from its children and re-parents each alternate under it, so Unity
    gets ``<name>`` with children ``<name>_LOD0``, ``<name>_LOD1``, ... (its own
    LOD naming); a client ignoring MSFT_lod (glTFast) draws ``<name>_LOD0`` once.
    """
    top: dict = {"name": node.name, "children": [], "extras": _role(node.role)}
    index = len(nodes)
    nodes.append(top)
    top["children"].append(len(nodes))
    nodes.append(_level(node, 0, mesh_ids[0], step))
    _alternates(top, node, mesh_ids, step, nodes, used)
    return index


def _level_nodes(
    node: MeshNode, mesh_ids: list[int], step: float | None, nodes: list[dict], used: set[str]
) -> int:
    """``nodes``: a mesh-less ``<name>`` with every level as a child ``<name>_LOD<n>``,
    nothing required. Levels above 0 carry KHR_node_visibility ``visible: false``
    (used, not required), so Godot 4.5+ shows LOD0 alone until an import script
    sets visibility ranges; the coverage thresholds stay in ``<name>``'s extras."""
    top: dict = {
        "name": node.name,
        "children": [],
        "extras": {**_role(node.role), msft_lod.COVERAGE_KEY: [float(c) for c in node.coverage]},
    }
    index = len(nodes)
    nodes.append(top)
    for level, mesh in enumerate(mesh_ids):
        top["children"].append(len(nodes))
        child = _level(node, level, mesh, step)
        node_visibility.write(child, visible=level == 0)
        nodes.append(child)
    used.add(node_visibility.NAME)
    return index


# The target's ``gltf_lods`` decision -> the function laying out one node's LOD chain
# (mesh indices LOD0 first, the chain's position grid step or None; appends its nodes,
# adds the extensions it uses, returns the scene node's index).
BuildLevels = Callable[[MeshNode, list[int], float | None, list[dict], set[str]], int]


@dataclass(frozen=True)
class LodLayout:
    """One ``gltf_lods`` value: what it writes (``build``) and what every LOD group of
    the file then looks like, which ``check`` holds the file to (check/targets.py).

    msft_lod: the group switches through MSFT_lod (else through level children);
    owner_draws: the group's node draws LOD0 itself (else it is mesh-less);
    named: every level's node is named ``<group name>_LOD<n>``;
    hidden: levels above 0 carry KHR_node_visibility ``visible: false``.
    """

    build: BuildLevels
    msft_lod: bool
    owner_draws: bool
    named: bool
    hidden: bool


# One entry per CHOICES["gltf_lods"] value (targets/__init__.py says what each means).
LOD_LAYOUTS: dict[str, LodLayout] = {
    "msft_lod": LodLayout(_msft_lod, msft_lod=True, owner_draws=True, named=False, hidden=False),
    "msft_lod+names": LodLayout(
        _msft_lod_named, msft_lod=True, owner_draws=False, named=True, hidden=False
    ),
    "nodes": LodLayout(_level_nodes, msft_lod=False, owner_draws=False, named=True, hidden=True),
}


def _chain_step(enc: _Encoding, chain, share: float = 1.0) -> float | None:
    """The position grid step of a node's LOD chain (``share`` of the tolerance),
    None when positions are float."""
    if not enc.positions:
        return None
    extent = max(_extent(m) for m in chain)
    step = encode.position_step(enc.radius, extent, encode.TOLERANCE * share)
    return encode.keep_triangles([_triangles(m) for m in chain], step, extent)


def _triangles(mesh: TriMesh) -> np.ndarray:
    """(m, 3, 3) float32 corners of a mesh's triangles."""
    if mesh.indices is None:
        return mesh.positions[: mesh.vertex_count // 3 * 3].reshape(-1, 3, 3)
    return mesh.positions[mesh.indices]


def _dequantize(node: dict, step: float | None) -> None:
    """Give a node drawing a quantised mesh the scale that dequantises it."""
    if step is not None:
        node["scale"] = [step] * 3


def _gpu_instances(
    buf: _Buffer, name: str, mesh: int, inst, sel: np.ndarray, enc: _Encoding, step: float | None
) -> dict:
    """One node drawing ``mesh`` at every selected instance (EXT_mesh_gpu_instancing).

    The instance scales are multiplied by the mesh's position grid ``step`` when it
    is quantised (the instance transform applies before the node's, so no node
    can dequantise it). With quantised instance transforms, ROTATION is snorm16
    (meshopt's QUATERNION filter when compressed); TRANSLATION and SCALE stay
    float, the only type the extension allows them, compressed through the
    EXPONENTIAL filter with the mantissa bits that keep half the tolerance."""
    node: dict = {"name": name, "mesh": mesh}
    t = np.ascontiguousarray(inst.positions[sel], np.float32)
    r = np.ascontiguousarray(inst.rotations[sel], np.float32)
    s = inst.scales[sel] if step is None else inst.scales[sel] * np.float32(step)
    s = np.ascontiguousarray(s, np.float32)
    if enc.instances:
        k = int(t.shape[0])
        float3 = {"componentType": FLOAT, "count": k, "type": "VEC3"}
        rot = {"componentType": SHORT, "normalized": True, "count": k, "type": "VEC4"}
        q = unit_quaternions(r)
        if buf.compress:
            bits = encode.exponent_bits(t, encode.TOLERANCE * enc.radius / 2)
            t_rows, s_rows = meshopt_ext.exponential(t, bits), meshopt_ext.exponential(s, bits)
            r_rows, r_filter, ts_filter = meshopt_ext.quaternion(q), "QUATERNION", "EXPONENTIAL"
        else:
            t_rows, s_rows, r_rows = t, s, encode.snorm16(q)
            r_filter = ts_filter = "NONE"
        attrs = {
            "TRANSLATION": buf.add_rows(
                t_rows, float3, target=None, mode="ATTRIBUTES", filt=ts_filter
            ),
            "ROTATION": buf.add_rows(r_rows, rot, target=None, mode="ATTRIBUTES", filt=r_filter),
            "SCALE": buf.add_rows(
                s_rows, dict(float3), target=None, mode="ATTRIBUTES", filt=ts_filter
            ),
        }
        node["extensions"] = {gpu_instancing.NAME: {"attributes": attrs}}
    else:

        def add(data: np.ndarray, accessor: dict) -> int:
            return buf.add(data, target=None, accessor=accessor)

        node["extensions"] = {gpu_instancing.NAME: gpu_instancing.write(add, t, r, s)}
    node["extras"] = _role(inst.role)
    return node


def _plain_instances(
    name: str, mesh: int, inst, sel: np.ndarray, step: float | None = None, exact: bool = False
) -> list[dict]:
    """One plain node per selected instance, for engines without the extension
    (the scales multiplied by the mesh's position ``step`` when it is quantised),
    named ``<name>_<instance index>``; ``exact``: the first is named ``<name>`` itself
    (the body node an engine matches collider pieces to: targets.colliders)."""
    t = inst.positions[sel].astype(np.float64).tolist()
    r = inst.rotations[sel].astype(np.float64).tolist()
    scales = inst.scales[sel].astype(np.float64)
    s = (scales if step is None else scales * step).tolist()
    return [
        {
            "name": name if exact and k == 0 else f"{name}_{i}",
            "mesh": mesh,
            "translation": ti,
            "rotation": ri,
            "scale": si,
            "extras": _role(inst.role),
        }
        for k, (i, ti, ri, si) in enumerate(zip(sel.tolist(), t, r, s, strict=True))
    ]


def _json_bytes(doc: dict) -> bytes:
    return json.dumps(doc, separators=(",", ":"), allow_nan=False, ensure_ascii=True).encode()


def to_glb(scene: Scene, stem: str) -> dict[str, bytes]:
    """``{stem}.glb``: header, JSON chunk padded with spaces, BIN chunk padded with zeros."""
    return {name: bytes(parts) for name, parts in glb_parts(scene, stem).items()}


def glb_parts(scene: Scene, stem: str) -> dict[str, Parts]:
    """``to_glb``'s file as Parts: the header, the JSON chunk and the scene's arrays
    themselves, in file order (planetbake.output writes them without joining)."""
    doc, chunks = document(scene)
    size = sum(c.nbytes if isinstance(c, memoryview) else len(c) for c in chunks)
    # a multiple of 4: every view is padded; a fallback buffer (meshopt) after it
    doc["buffers"] = [{"byteLength": size}, *doc.get("buffers", [])[1:]]
    js = _json_bytes(doc)
    js += b" " * ((-len(js)) % 4)
    total = 12 + 8 + len(js) + 8 + size
    head = [
        struct.pack("<4sII", b"glTF", 2, total),
        struct.pack("<I4s", len(js), b"JSON"),
        js,
        struct.pack("<I4s", size, b"BIN\0"),
    ]
    return {f"{stem}.glb": Parts([*head, *chunks])}


def to_gltf(scene: Scene, stem: str) -> dict[str, bytes]:
    """``{stem}.gltf`` (indented JSON) and ``{stem}.bin``, referenced by a relative URI."""
    doc, chunks = document(scene)
    binary = b"".join(chunks)
    # The URI is relative to the .gltf itself: ``assets/tree_0`` is beside ``assets/tree_0.bin``.
    main = {"uri": f"{stem.rsplit('/', 1)[-1]}.bin", "byteLength": len(binary)}
    doc["buffers"] = [main, *doc.get("buffers", [])[1:]]
    js = json.dumps(doc, indent=1, allow_nan=False, ensure_ascii=True).encode() + b"\n"
    return {f"{stem}.gltf": js, f"{stem}.bin": binary}
