"""EXT_mesh_gpu_instancing: one node drawing its mesh at many transforms.

Per-instance TRANSLATION (VEC3), ROTATION (VEC4, unit xyzw quaternions) and
SCALE (VEC3) accessors, float32, in the node's space; every attribute has the
same count. The writer keeps the views untargeted (they are not vertex data).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ...geometry.instances import Instances
from ..constants import BYTE, FLOAT, SHORT
from ..spec import P

NAME = "EXT_mesh_gpu_instancing"
SCHEMA = {"attributes": P("map", True, ref="accessors")}
# Attribute -> (accessor type, components); the only ones planetbake reads.
ATTRIBUTES = {"TRANSLATION": ("VEC3", 3), "ROTATION": ("VEC4", 4), "SCALE": ("VEC3", 3)}
# Attribute -> the (componentType, normalized) pairs the extension allows (its table;
# KHR_mesh_quantization does not widen it): only ROTATION may be normalized integers.
COMPONENT_TYPES = {
    "TRANSLATION": frozenset({(FLOAT, False)}),
    "ROTATION": frozenset({(FLOAT, False), (BYTE, True), (SHORT, True)}),
    "SCALE": frozenset({(FLOAT, False)}),
}


def write(add: Callable[[np.ndarray, dict], int], translation, rotation, scale) -> dict:
    """The extension object for (k, 3), (k, 4), (k, 3) transforms; ``add(array,
    accessor)`` stores one float32 array as an untargeted view and returns its
    accessor index."""
    out = {}
    for key, data in (("TRANSLATION", translation), ("ROTATION", rotation), ("SCALE", scale)):
        kind, _ = ATTRIBUTES[key]
        a = np.ascontiguousarray(data, np.float32)
        out[key] = add(a, {"componentType": FLOAT, "count": int(a.shape[0]), "type": kind})
    return {"attributes": out}


def extension(node: dict) -> dict | None:
    """The node's extension object, or None."""
    extensions = node.get("extensions")
    ext = extensions.get(NAME) if isinstance(extensions, dict) else None
    return ext if isinstance(ext, dict) else None


def problems(doc: dict, node_index: int) -> list[tuple[str, str]]:
    """(pointer, message) for attributes of the wrong type or with different counts
    (read from the JSON alone: nothing is allocated)."""
    node = doc["nodes"][node_index]
    ext = extension(node)
    if ext is None:
        return []
    pointer = f"/nodes/{node_index}/extensions/{NAME}/attributes"
    accessors = doc.get("accessors") or []
    counts: dict[str, int] = {}
    out: list[tuple[str, str]] = []
    for key, acc_index in (ext.get("attributes") or {}).items():
        if key not in ATTRIBUTES or not isinstance(acc_index, int):
            continue
        if not 0 <= acc_index < len(accessors) or not isinstance(accessors[acc_index], dict):
            continue  # a reference problem
        acc = accessors[acc_index]
        kind, _ = ATTRIBUTES[key]
        if acc.get("type") != kind:
            out.append(
                (
                    f"{pointer}/{key}",
                    f"accessor {acc_index} is {acc.get('type')!r}, expected {kind}",
                )
            )
        if isinstance(acc.get("count"), int):
            counts[key] = acc["count"]
    if len(set(counts.values())) > 1:
        out.append(
            (
                pointer,
                "attributes have different counts "
                + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())),
            )
        )
    return out


def read(node: dict, accessor: Callable[[int], np.ndarray]) -> Instances | None:
    """The node's transforms, or None without the extension. ``node`` has passed
    :func:`problems`; ``accessor(index)`` reads one accessor as a float array."""
    ext = extension(node)
    if ext is None:
        return None
    attrs = ext.get("attributes") or {}
    arrays = {
        key: np.asarray(accessor(attrs[key]), np.float32) for key in ATTRIBUTES if key in attrs
    }
    k = next(iter(arrays.values())).shape[0] if arrays else 0
    if "ROTATION" not in arrays:
        arrays["ROTATION"] = np.tile(np.array([0, 0, 0, 1], np.float32), (k, 1))
    for key, value in (("TRANSLATION", 0.0), ("SCALE", 1.0)):
        if key not in arrays:
            arrays[key] = np.full((k, 3), value, np.float32)
    # Read as stored (no renormalising: check judges the file's quaternions); the
    # node instances its one mesh, so every prototype index is 0.
    prototypes = np.zeros(k, np.int32)
    return Instances(arrays["TRANSLATION"], arrays["ROTATION"], arrays["SCALE"], prototypes)
