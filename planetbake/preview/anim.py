"""Animated images from frames: APNG (acTL / fcTL / fdAT chunks) and GIF89a (LZW).

Pure functions of uint8 arrays returning bytes; deterministic (fixed zlib
level, a palette chosen by counting, no timestamps). The encoders take any
iterable of frames and hold one raw frame at a time: APNG compresses each as
it arrives, GIF keeps each frame's 15-bit colour bins zlib-compressed until
the global palette (counted over every frame) is known. What they keep is
about the size of the file they return.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable
from fractions import Fraction

import numpy as np

from ..images import PNG_MAGIC, png_chunk, png_ihdr, png_image_data


def _delay(fps: float) -> tuple[int, int]:
    frac = Fraction(1.0 / fps).limit_denominator(1000)
    return frac.numerator, frac.denominator


def encode_apng(frames: Iterable[np.ndarray], fps: float = 12.0, loops: int = 0) -> bytes:
    """An animated PNG of equal-sized (h, w, 3|4) uint8 frames, looping ``loops``
    times (0 forever). The first frame is the default image, so viewers without
    APNG support show it as a still. ``frames`` may be a generator: each frame
    is compressed as it arrives and dropped."""
    num, den = _delay(fps)
    parts: list[bytes] = []
    first_shape = None
    seq = count = 0
    for i, frame in enumerate(frames):
        img = np.ascontiguousarray(frame, dtype=np.uint8)
        if first_shape is None:
            first_shape = img.shape
        elif img.shape != first_shape:
            raise ValueError(f"frame {i} is {img.shape}, frame 0 is {first_shape}")
        h, w = img.shape[:2]
        # dispose_op 0 (none), blend_op 0 (source): every frame replaces the last.
        fctl = struct.pack(">IIIIIHHBB", seq, w, h, 0, 0, num, den, 0, 0)
        parts.append(png_chunk(b"fcTL", fctl))
        seq += 1
        data = png_image_data(img)
        del img
        if i == 0:
            parts.append(png_chunk(b"IDAT", data))
        else:
            parts.append(png_chunk(b"fdAT", struct.pack(">I", seq) + data))
            seq += 1
        count += 1
    if first_shape is None:
        raise ValueError("no frames")
    h, w, c = first_shape
    head = [PNG_MAGIC, png_ihdr(w, h, c), png_chunk(b"acTL", struct.pack(">II", count, loops))]
    return b"".join([*head, *parts, png_chunk(b"IEND", b"")])


def png_frames(data: bytes) -> tuple[int, int, int]:
    """(width, height, frame count) of a PNG or APNG (1 for a still PNG)."""
    if data[:8] != PNG_MAGIC:
        raise ValueError("not a PNG")
    offset, frames, size = 8, 1, (0, 0)
    while offset + 8 <= len(data):
        length, tag = struct.unpack_from(">I4s", data, offset)
        payload = data[offset + 8 : offset + 8 + length]
        if tag == b"IHDR":
            size = struct.unpack_from(">II", payload)
        elif tag == b"acTL":
            frames = struct.unpack_from(">I", payload)[0]
        offset += 12 + length
    return size[0], size[1], frames


# --- GIF ------------------------------------------------------------------------


def palette(frames: list[np.ndarray], size: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """((size, 3) uint8 colours, (k,) bins): the k <= size most used colours of
    ``frames`` at 5 bits per channel, each the mean of the pixels in its bin (ties
    broken by bin number), and those bins (r << 10 | g << 5 | b)."""
    rgb = np.concatenate([f[..., :3].reshape(-1, 3) for f in frames]).astype(np.int64)
    bins = ((rgb >> 3) * np.array([1024, 32, 1])).sum(axis=1)
    counts = np.bincount(bins, minlength=32768)
    order = np.lexsort((np.arange(32768), -counts))
    chosen = order[: min(size, int((counts > 0).sum()))]
    sums = np.stack([np.bincount(bins, rgb[:, k], minlength=32768) for k in range(3)], axis=1)
    colours = np.round(sums[chosen] / counts[chosen, None]).astype(np.uint8)
    out = np.zeros((size, 3), np.uint8)
    out[: len(colours)] = colours
    return out, chosen


def nearest_lut(pal: np.ndarray) -> np.ndarray:
    """(32768,) uint8: the index of the nearest ``pal`` (n, 3) colour to each 5-bit bin."""
    centres = (np.arange(32) * 8 + 4).astype(np.float64)
    grid = np.stack(np.meshgrid(centres, centres, centres, indexing="ij"), -1).reshape(-1, 3)
    p = pal.astype(np.float64)
    lut = np.empty(32768, np.uint8)
    for start in range(0, 32768, 4096):  # bounded memory: 4096 x 256 distances at a time
        g = grid[start : start + 4096]
        d = ((g[:, None, :] - p[None, :, :]) ** 2).sum(axis=2)
        lut[start : start + 4096] = d.argmin(axis=1)
    return lut


def quantize(frame: np.ndarray, lut: np.ndarray) -> np.ndarray:
    """(h, w) uint8 palette indices of an (h, w, 3|4) frame through ``nearest_lut``."""
    rgb = frame[..., :3].astype(np.int64)
    return lut[((rgb >> 3) * np.array([1024, 32, 1])).sum(axis=-1)]


def lzw_encode(indices: bytes, min_code_size: int = 8) -> bytes:
    """GIF's variable-width LZW of palette indices (codes packed LSB first)."""
    clear, end = 1 << min_code_size, (1 << min_code_size) + 1
    out = bytearray()
    acc = nbits = 0

    def emit(code: int, width: int) -> None:
        nonlocal acc, nbits
        acc |= code << nbits
        nbits += width
        while nbits >= 8:
            out.append(acc & 0xFF)
            acc >>= 8
            nbits -= 8

    width = min_code_size + 1
    table: dict[int, int] = {}
    next_code = end + 1
    emit(clear, width)
    if not indices:
        emit(end, width)
        return bytes(out) + (bytes([acc]) if nbits else b"")
    prefix = indices[0]
    for b in indices[1:]:
        key = (prefix << 8) | b
        code = table.get(key)
        if code is not None:
            prefix = code
            continue
        emit(prefix, width)
        if next_code < 4096:
            table[key] = next_code
            # The decoder widens its codes once its next free slot needs more bits.
            if next_code == (1 << width) and width < 12:
                width += 1
            next_code += 1
        else:
            emit(clear, width)
            table.clear()
            next_code, width = end + 1, min_code_size + 1
        prefix = b
    emit(prefix, width)
    emit(end, width)
    if nbits:
        out.append(acc & 0xFF)
    return bytes(out)


def _sub_blocks(data: bytes) -> bytes:
    blocks = [bytes([len(data[i : i + 255])]) + data[i : i + 255] for i in range(0, len(data), 255)]
    return b"".join(blocks) + b"\0"


_BIN_WEIGHTS = np.array([1024, 32, 1])


def _bins(frame: np.ndarray) -> np.ndarray:
    """(h, w) int64 5-bit-per-channel colour bins (r << 10 | g << 5 | b) of a frame."""
    return ((frame[..., :3].astype(np.int64) >> 3) * _BIN_WEIGHTS).sum(axis=-1)


def encode_gif(frames: Iterable[np.ndarray], fps: float = 12.0, loops: int = 0) -> bytes:
    """An animated GIF89a of equal-sized (h, w, 3|4) uint8 frames with one global
    palette; pixels with alpha below 128 become transparent (index 0).

    ``frames`` may be a generator. The palette needs every frame, so a first
    pass counts colours into 32768 bins and keeps each frame's bins (uint16)
    and transparency zlib-compressed; the second quantizes them. The bytes are
    those of ``palette`` and ``quantize`` over all frames at once."""
    counts = np.zeros(32768, np.int64)
    sums = np.zeros((32768, 3), np.float64)
    kept: list[tuple[bytes, bytes | None]] = []
    shape = None
    for i, frame in enumerate(frames):
        if shape is None:
            shape = frame.shape
        elif frame.shape != shape:
            raise ValueError(f"frame {i} is {frame.shape}, frame 0 is {shape}")
        bins = _bins(frame)
        clear = frame[..., 3] < 128 if shape[2] == 4 else None
        counted = bins if clear is None else bins[~clear]
        rgb = frame[..., :3] if clear is None else frame[..., :3][~clear]
        rgb = rgb.reshape(-1, 3).astype(np.int64)
        counts += np.bincount(counted.ravel(), minlength=32768)
        for k in range(3):
            sums[:, k] += np.bincount(counted.ravel(), rgb[:, k], minlength=32768)
        mask = None if clear is None else zlib.compress(np.packbits(clear).tobytes(), 1)
        kept.append((zlib.compress(bins.astype(np.uint16).tobytes(), 1), mask))
        del bins, clear, counted, rgb
    if shape is None:
        raise ValueError("no frames")
    h, w = shape[:2]
    transparent = shape[2] == 4
    reserved = 1 if transparent else 0
    size = 256 - reserved
    order = np.lexsort((np.arange(32768), -counts))
    chosen = order[: min(size, int((counts > 0).sum()))]
    pal = np.zeros((256, 3), np.uint8)
    pal[reserved : reserved + len(chosen)] = np.round(sums[chosen] / counts[chosen, None])
    lut = nearest_lut(pal[reserved:])
    lut[chosen] = np.arange(len(chosen))  # a colour of the palette maps to itself
    delay = max(1, round(100.0 / fps))
    parts = [
        b"GIF89a",
        struct.pack("<HHBBB", w, h, 0xF7, 0, 0),  # global table of 256 colours
        pal.tobytes(),
        b"\x21\xff\x0bNETSCAPE2.0\x03\x01" + struct.pack("<H", loops) + b"\0",
    ]
    flags = (2 << 2) | (1 if transparent else 0)  # dispose to background
    while kept:
        packed, mask = kept.pop(0)
        bins = np.frombuffer(zlib.decompress(packed), np.uint16).reshape(h, w)
        idx = lut[bins] + np.uint8(reserved)
        if mask is not None:
            cleared = np.unpackbits(np.frombuffer(zlib.decompress(mask), np.uint8), count=h * w)
            idx[cleared.reshape(h, w).astype(bool)] = 0
        parts.append(b"\x21\xf9\x04" + struct.pack("<BHB", flags, delay, 0) + b"\0")
        parts.append(b"\x2c" + struct.pack("<HHHHB", 0, 0, w, h, 0))
        parts.append(b"\x08" + _sub_blocks(lzw_encode(idx.tobytes(), 8)))
    parts.append(b"\x3b")
    return b"".join(parts)


def gif_frames(data: bytes) -> tuple[int, int, int]:
    """(width, height, frame count) of a GIF (walks the blocks, decodes nothing)."""
    if data[:6] not in (b"GIF87a", b"GIF89a"):
        raise ValueError("not a GIF")
    w, h, flags = struct.unpack_from("<HHB", data, 6)
    offset = 13 + (3 * (2 << (flags & 7)) if flags & 0x80 else 0)
    frames = 0

    def skip_blocks(i: int) -> int:
        while data[i]:
            i += data[i] + 1
        return i + 1

    while offset < len(data) and data[offset] != 0x3B:
        if data[offset] == 0x21:
            offset = skip_blocks(offset + 2)
        elif data[offset] == 0x2C:
            frames += 1
            local = data[offset + 9]
            offset += 10 + (3 * (2 << (local & 7)) if local & 0x80 else 0)
            offset = skip_blocks(offset + 1)
        else:
            raise ValueError(f"unexpected GIF block 0x{data[offset]:02x} at {offset}")
    return w, h, frames
