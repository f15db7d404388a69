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
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable

import numpy as np

from .. import __version__
from ..geometry.mesh import TriMesh
from ..materials import Material, emissive_split, roughness, specular_color_factor
from ..scene import MeshNode, Role, Scene
from .constants import (
    ARRAY_BUFFER,
    ELEMENT_ARRAY_BUFFER,
    FLOAT,
    LINEAR,
    LINEAR_MIPMAP_LINEAR,
    LOD_KEY,
    REPEAT,
    ROLE_KEY,
    TRIANGLES,
    UNSIGNED_INT,
    UNSIGNED_SHORT,
)
from .extensions import emissive_strength, gpu_instancing, msft_lod, node_visibility, specular


class _Buffer:
    """Accumulates 4-byte aligned buffer views and their accessors.

    The views are kept as memoryviews of the arrays themselves, not copies:
    the file's bytes are joined once, at the end (a level-8 planet is about
    190 MB, and every copy of it costs a tenth of a second or more).
    """

    def __init__(self) -> None:
        self.chunks: list[bytes | memoryview] = []
        self.length = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, raw: bytes | memoryview, target: int | None = None) -> int:
        """Append ``raw`` as a new buffer view (padded to 4 bytes); its index."""
        size = raw.nbytes if isinstance(raw, memoryview) else len(raw)
        view = {"buffer": 0, "byteOffset": self.length, "byteLength": size}
        if target is not None:
            view["target"] = target
        self.views.append(view)
        pad = (-size) % 4
        self.chunks.append(raw)
        if pad:
            self.chunks.append(b"\0" * pad)
        self.length += size + pad
        return len(self.views) - 1

    def add(self, data: np.ndarray, *, target: int | None, accessor: dict) -> int:
        """Append ``data`` as a view with one accessor; the accessor's index."""
        raw = np.ascontiguousarray(data).data.cast("B")
        self.accessors.append({"bufferView": self.view(raw, target), **accessor})
        return len(self.accessors) - 1


def _vec3(buf: _Buffer, a: np.ndarray) -> int:
    a = np.ascontiguousarray(a, dtype=np.float32)
    acc: dict = {"componentType": FLOAT, "count": int(a.shape[0]), "type": "VEC3"}
    return buf.add(a, target=ARRAY_BUFFER, accessor=acc)


def _primitive(buf: _Buffer, mesh: TriMesh, material: int) -> dict:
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
    prim: dict = {"attributes": attributes}
    if mesh.indices is not None:
        small = mesh.vertex_count < 65536
        idx = mesh.indices.reshape(-1).astype(np.uint16 if small else np.uint32)
        prim["indices"] = buf.add(
            idx,
            target=ELEMENT_ARRAY_BUFFER,
            accessor={
                "componentType": UNSIGNED_SHORT if small else UNSIGNED_INT,
                "count": int(idx.shape[0]),
                "type": "SCALAR",
            },
        )
    prim["material"] = material
    prim["mode"] = TRIANGLES
    return prim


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
    buf = _Buffer()
    material_parts, used, material_index = _materials(scene, buf)

    meshes: list[dict] = []
    nodes: list[dict] = []
    roots: list[int] = []
    layout = LOD_LAYOUTS[scene.target.gltf_lods]
    for node in scene.nodes:
        mesh_ids = []
        for i, mesh in enumerate(node.chain):
            suffix = f"_LOD{i}" if node.lods else ""
            meshes.append(
                {
                    "name": node.name + suffix,
                    "primitives": [_primitive(buf, mesh, material_index[node.material])],
                }
            )
            mesh_ids.append(len(meshes) - 1)
        if node.lods:
            roots.append(layout(node, mesh_ids, nodes, used))
        else:
            roots.append(len(nodes))
            nodes.append({"name": node.name, "mesh": mesh_ids[0], "extras": _role(node.role)})

    for inst in scene.instancers:
        roots.append(len(nodes))
        parent: dict = {"name": inst.name, "children": [], "extras": _role(inst.role)}
        nodes.append(parent)
        for k, proto in enumerate(inst.prototypes):
            sel = np.nonzero(inst.proto_indices == k)[0]
            if sel.size == 0:
                continue
            prim = _primitive(buf, proto.mesh, material_index[proto.material])
            meshes.append({"name": proto.name, "primitives": [prim]})
            mesh_id = len(meshes) - 1
            if scene.instancing == "gpu":
                parent["children"].append(len(nodes))
                nodes.append(_gpu_instances(buf, f"{inst.name}_{proto.name}", mesh_id, inst, sel))
                used.add(gpu_instancing.NAME)
            else:
                first = len(nodes)
                nodes.extend(_plain_instances(proto.name, mesh_id, inst, sel))
                parent["children"].extend(range(first, len(nodes)))

    doc: dict = {
        "asset": {
            "version": "2.0",
            "generator": f"planetbake {__version__}",
            "extras": scene.metadata,
        },
    }
    if used:
        doc["extensionsUsed"] = sorted(used)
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


def _level(node: MeshNode, level: int, mesh: int) -> dict:
    """The node drawing LOD ``level`` of ``node``, named ``<name>_LOD<level>``, with its
    role and level recorded."""
    return {
        "name": f"{node.name}_LOD{level}",
        "mesh": mesh,
        "extras": {**_role(node.role), LOD_KEY: level},
    }


def _msft_lod(node: MeshNode, mesh_ids: list[int], nodes: list[dict], used: set[str]) -> int:
    """``msft_lod``: the node draws LOD0 itself and switches to alternates LOD1, LOD2,
    ... kept out of the scene (MSFT_lod); the scene node's index."""
    top: dict = {"name": node.name, "mesh": mesh_ids[0], "extras": {**_role(node.role), LOD_KEY: 0}}
    index = len(nodes)
    nodes.append(top)
    alternates = []
    for level, mesh in enumerate(mesh_ids[1:], start=1):
        alternates.append(len(nodes))
        nodes.append(_level(node, level, mesh))
    msft_lod.write(top, alternates, node.coverage)
    used.add(msft_lod.NAME)
    return index


def _msft_lod_named(node: MeshNode, mesh_ids: list[int], nodes: list[dict], used: set[str]) -> int:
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
    nodes.append(_level(node, 0, mesh_ids[0]))
    alternates = []
    for level, mesh in enumerate(mesh_ids[1:], start=1):
        alternates.append(len(nodes))
        nodes.append(_level(node, level, mesh))
    msft_lod.write(top, alternates, node.coverage)
    used.add(msft_lod.NAME)
    return index


def _level_nodes(node: MeshNode, mesh_ids: list[int], nodes: list[dict], used: set[str]) -> int:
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
        child = _level(node, level, mesh)
        node_visibility.write(child, visible=level == 0)
        nodes.append(child)
    used.add(node_visibility.NAME)
    return index


# The target's ``gltf_lods`` decision -> the function laying out one node's LOD chain
# (appends its nodes, adds the extensions it uses, returns the scene node's index).
LOD_LAYOUTS: dict[str, Callable[[MeshNode, list[int], list[dict], set[str]], int]] = {
    "msft_lod": _msft_lod,
    "msft_lod+names": _msft_lod_named,
    "nodes": _level_nodes,
}


def _gpu_instances(buf: _Buffer, name: str, mesh: int, inst, sel: np.ndarray) -> dict:
    """One node drawing ``mesh`` at every selected instance (EXT_mesh_gpu_instancing)."""

    def add(data: np.ndarray, accessor: dict) -> int:
        return buf.add(data, target=None, accessor=accessor)

    ext = gpu_instancing.write(add, inst.positions[sel], inst.rotations[sel], inst.scales[sel])
    return {
        "name": name,
        "mesh": mesh,
        "extensions": {gpu_instancing.NAME: ext},
        "extras": _role(inst.role),
    }


def _plain_instances(name: str, mesh: int, inst, sel: np.ndarray) -> list[dict]:
    """One plain node per selected instance, for engines without the extension."""
    t = inst.positions[sel].astype(np.float64).tolist()
    r = inst.rotations[sel].astype(np.float64).tolist()
    s = inst.scales[sel].astype(np.float64).tolist()
    return [
        {
            "name": f"{name}_{i}",
            "mesh": mesh,
            "translation": ti,
            "rotation": ri,
            "scale": si,
            "extras": _role(inst.role),
        }
        for i, ti, ri, si in zip(sel.tolist(), t, r, s, strict=True)
    ]


def _json_bytes(doc: dict) -> bytes:
    return json.dumps(doc, separators=(",", ":"), allow_nan=False, ensure_ascii=True).encode()


def to_glb(scene: Scene, stem: str) -> dict[str, bytes]:
    """``{stem}.glb``: header, JSON chunk padded with spaces, BIN chunk padded with zeros."""
    doc, chunks = document(scene)
    size = sum(c.nbytes if isinstance(c, memoryview) else len(c) for c in chunks)
    doc["buffers"] = [{"byteLength": size}]  # a multiple of 4: every view is padded
    js = _json_bytes(doc)
    js += b" " * ((-len(js)) % 4)
    total = 12 + 8 + len(js) + 8 + size
    head = [
        struct.pack("<4sII", b"glTF", 2, total),
        struct.pack("<I4s", len(js), b"JSON"),
        js,
        struct.pack("<I4s", size, b"BIN\0"),
    ]
    return {f"{stem}.glb": b"".join([*head, *chunks])}  # the one copy of the data


def to_gltf(scene: Scene, stem: str) -> dict[str, bytes]:
    """``{stem}.gltf`` (indented JSON) and ``{stem}.bin``, referenced by a relative URI."""
    doc, chunks = document(scene)
    binary = b"".join(chunks)
    # The URI is relative to the .gltf itself: ``assets/tree_0`` is beside ``assets/tree_0.bin``.
    doc["buffers"] = [{"uri": f"{stem.rsplit('/', 1)[-1]}.bin", "byteLength": len(binary)}]
    js = json.dumps(doc, indent=1, allow_nan=False, ensure_ascii=True).encode() + b"\n"
    return {f"{stem}.gltf": js, f"{stem}.bin": binary}
