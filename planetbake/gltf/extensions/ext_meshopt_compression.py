"""EXT_meshopt_compression: buffer views stored in meshoptimizer's codecs.

A compressed view keeps its plain form's place in a *fallback* buffer (no uri,
``extensions.EXT_meshopt_compression.fallback: true``, no bytes: the extension
is then required) and names where its compressed bytes are: ``buffer``,
``byteOffset``, ``byteLength`` of the stream, ``byteStride`` and ``count`` of
the decoded elements, ``mode`` (ATTRIBUTES: vertex rows of 4..256 bytes in
fours; TRIANGLES: a triangle list's indices; INDICES: any index sequence, both
2 or 4 bytes each) and ``filter`` (NONE, OCTAHEDRAL, QUATERNION, EXPONENTIAL;
ATTRIBUTES only). Decoded, a view holds count * byteStride bytes, which must
be its byteLength. The codec is meshoptimizer's own (the ``meshopt`` binding,
release 1.3, as gltfpack 1.3), stream version 0 as the extension requires.
"""

from __future__ import annotations

import numpy as np

from ..spec import P, ref

NAME = "EXT_meshopt_compression"
MODES = ("ATTRIBUTES", "TRIANGLES", "INDICES")
FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL")
# One spec for both objects that carry the extension: a bufferView's (buffer,
# byteLength, byteStride, count, mode required: see problems) and a buffer's
# (fallback).
SCHEMA = {
    "buffer": ref("buffers"),
    "byteOffset": P("int", lo=0, hi=2**53),
    "byteLength": P("int", lo=1, hi=2**53),
    "byteStride": P("int", lo=1, hi=256),
    "count": P("int", lo=1, hi=2**53),
    "mode": P("str", enum=MODES),
    "filter": P("str", enum=FILTERS),
    "fallback": P("bool"),
}
VIEW_REQUIRED = ("buffer", "byteLength", "byteStride", "count", "mode")


class MeshoptError(ValueError):
    """A stream the decoder refuses (corrupt, truncated, or not what it claims)."""


def encode(data: np.ndarray, mode: str) -> bytes:
    """The compressed stream of ``data``: (count, stride) rows of bytes or of any
    dtype (ATTRIBUTES), or a flat uint16/uint32 index array (TRIANGLES, INDICES)."""
    import meshopt  # the codec is imported by the files that need it only

    if mode == "ATTRIBUTES":
        return meshopt.encode_gltf_buffer(np.ascontiguousarray(data), mode, 0)
    return meshopt.encode_gltf_buffer(np.ascontiguousarray(data, np.uint32), mode)


def octahedral(normals: np.ndarray) -> np.ndarray:
    """(n, 3) unit normals as the OCTAHEDRAL filter's (n, 4) int8 rows (8 bits):
    the decoder turns them back into snorm8 x y z (and a fourth byte)."""
    import meshopt

    values = np.zeros((normals.shape[0], 4), np.float32)
    values[:, :3] = normals
    return meshopt.encode_filter_oct(values, 4, 8).view(np.int8)


def quaternion(rotations: np.ndarray) -> np.ndarray:
    """(k, 4) unit xyzw quaternions as the QUATERNION filter's (k, 4) int16 rows
    (16 bits): decoded, snorm16 x y z w."""
    import meshopt

    return meshopt.encode_filter_quat(np.asarray(rotations, np.float32), 8, 16).view(np.int16)


def exponential(values: np.ndarray, bits: int) -> np.ndarray:
    """(k, n) floats as the EXPONENTIAL filter's (k, 4 n) byte rows, ``bits`` of
    mantissa and an exponent per component: decoded, float32."""
    import meshopt

    return meshopt.encode_filter_exp(np.asarray(values, np.float32), bits, "Separate")


def decode(stream: bytes | memoryview, count: int, stride: int, mode: str, filt: str) -> bytes:
    """The decoded bytes (count * stride) of a stream; MeshoptError when the
    decoder refuses it. The caller has bounded count * stride."""
    import meshopt

    data = np.frombuffer(stream, np.uint8)
    try:
        if mode == "ATTRIBUTES":
            out = meshopt.decode_gltf_buffer(
                data,
                count,
                stride,
                "ATTRIBUTES",
                None if filt == "NONE" else filt,
            )
        else:
            out = meshopt.decode_gltf_buffer(data, count, stride, mode)
    except (ValueError, RuntimeError) as exc:
        raise MeshoptError(f"the {mode} stream does not decode: {exc}") from None
    raw = np.ascontiguousarray(out).tobytes()
    if len(raw) != count * stride:
        raise MeshoptError(f"decoded {len(raw)} bytes, expected {count * stride}")
    return raw


def view_extension(view: dict) -> dict | None:
    """A bufferView's extension object, or None."""
    extensions = view.get("extensions") if isinstance(view, dict) else None
    ext = extensions.get(NAME) if isinstance(extensions, dict) else None
    return ext if isinstance(ext, dict) else None


def is_fallback(buffer: dict) -> bool:
    """Whether a buffer is a fallback with no bytes of its own."""
    ext = view_extension(buffer)
    return bool(ext and ext.get("fallback") is True) and "uri" not in buffer


def view_problems(view: dict, j: int, present: list[int | None]) -> list[tuple[str, str]]:
    """(pointer, message) for a compressed view a reader must not decode: a field
    missing, a stream outside the bytes present, a decoded size other than the
    view's byteLength, a stride or filter the mode does not allow. From the JSON
    and the byte counts alone."""
    ext = view_extension(view)
    if ext is None:
        return []
    where = f"/bufferViews/{j}/extensions/{NAME}"
    missing = [k for k in VIEW_REQUIRED if k not in ext]
    if missing:
        return [(where, f"required property '{missing[0]}' is missing")]
    fields = (ext["buffer"], ext.get("byteOffset", 0), ext["byteLength"], ext["byteStride"])
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (*fields, ext["count"])):
        return []  # a schema problem
    b, off, length, stride = fields
    out: list[tuple[str, str]] = []
    size = present[b] if 0 <= b < len(present) else None
    if size is None:
        out.append((f"{where}/buffer", f"buffer {b} has no bytes to decode"))
    elif off + length > size:
        out.append(
            (where, f"stream bytes {off}..{off + length} run past the {size} bytes of buffer {b}")
        )
    mode, filt = ext["mode"], ext.get("filter", "NONE")
    if mode == "ATTRIBUTES" and (stride % 4 or stride > 256):
        out.append((f"{where}/byteStride", f"{stride}: ATTRIBUTES rows are 4..256 bytes in fours"))
    if mode != "ATTRIBUTES" and stride not in (2, 4):
        out.append((f"{where}/byteStride", f"{stride}: {mode} are 2- or 4-byte indices"))
    if mode == "TRIANGLES" and ext["count"] % 3:
        out.append((f"{where}/count", f"{ext['count']} TRIANGLES indices, not a multiple of 3"))
    if filt != "NONE" and mode != "ATTRIBUTES":
        out.append((f"{where}/filter", f"{filt} applies to ATTRIBUTES only"))
    if filt in ("OCTAHEDRAL",) and stride not in (4, 8):
        out.append((f"{where}/filter", f"OCTAHEDRAL rows are 4 or 8 bytes, not {stride}"))
    if filt == "QUATERNION" and stride != 8:
        out.append((f"{where}/filter", f"QUATERNION rows are 8 bytes, not {stride}"))
    if filt == "EXPONENTIAL" and stride % 4:
        out.append((f"{where}/filter", f"EXPONENTIAL rows are whole floats, not {stride} bytes"))
    decoded = ext["count"] * stride
    if isinstance(view.get("byteLength"), int) and decoded != view["byteLength"]:
        out.append(
            (
                where,
                f"{ext['count']:,} elements of {stride} bytes decode to {decoded:,} bytes, "
                f"the view has {view['byteLength']:,}",
            )  # fmt: skip
        )
    return out
