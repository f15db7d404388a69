"""KHR_mesh_quantization: vertex attributes (and instance transforms) as integers.

The extension has no JSON object of its own; declaring it (and, because
engines without it would misread the data, requiring it) widens the component
types allowed per attribute. Non-normalized integers are dequantised by the
node's transform (planetbake: a uniform node ``scale``); normalized ones map
to [0, 1] / [-1, 1] (constants.NORMALIZE_DIVISORS). What the writer stores is
in gltf/encode.py.
"""

from __future__ import annotations

from ..constants import BYTE, FLOAT, SHORT, UNSIGNED_BYTE, UNSIGNED_SHORT

NAME = "KHR_mesh_quantization"
SCHEMA: dict = {}

# Semantic -> the (componentType, normalized) pairs allowed with the extension
# (its table; it does not widen EXT_mesh_gpu_instancing's, see gpu_instancing).
ALLOWED: dict[str, frozenset[tuple[int, bool]]] = {
    "POSITION": frozenset(
        {(FLOAT, False)}
        | {
            (t, n) for t in (BYTE, UNSIGNED_BYTE, SHORT, UNSIGNED_SHORT) for n in (False, True)
        }  # fmt: skip
    ),
    "NORMAL": frozenset({(FLOAT, False), (BYTE, True), (SHORT, True)}),
    "TANGENT": frozenset({(FLOAT, False), (BYTE, True), (SHORT, True)}),
    "TEXCOORD": frozenset(
        {(FLOAT, False), (UNSIGNED_BYTE, True), (UNSIGNED_SHORT, True)}
        | {(t, n) for t in (BYTE, UNSIGNED_BYTE, SHORT, UNSIGNED_SHORT) for n in (False, True)}
    ),
}
# Without the extension: float only.
CORE = frozenset({(FLOAT, False)})


def allowed(semantic: str, declared: bool) -> frozenset[tuple[int, bool]]:
    """The (componentType, normalized) pairs a reader accepts for ``semantic``
    (TEXCOORD_n as TEXCOORD), with or without the extension declared."""
    key = "TEXCOORD" if semantic.startswith("TEXCOORD_") else semantic
    return ALLOWED.get(key, CORE) if declared else CORE


def declared(doc: dict) -> bool:
    """Whether the document declares the extension in extensionsUsed."""
    used = doc.get("extensionsUsed")
    return isinstance(used, list) and NAME in used
