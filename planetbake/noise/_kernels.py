"""Numba kernels behind ``perlin3`` and the fractal sums; imported on first use.

Bit-identical to the numpy formulation they replaced (kept in
tests/test_noise.py as the reference): the same IEEE basic operations in the
same order, compiled without fastmath, so nothing is reassociated or fused
into a multiply-add.

Points go in blocks of ``BLOCK``, each block in three passes that the compiler
can vectorise (one loop over everything does not vectorise):

1. cell: the lattice cell, floor wrapped to 0..255, and the fractional part;
2. hash: the eight corner hashes from the doubled permutation table;
3. blend: the fades, the eight corner gradients and the trilinear blend.

A fractal sum runs all its octaves over one block while the block is in
cache, folding each octave into the sum in a fourth pass over the block, in
the order of the numpy formulas of fractal.py. The loop over blocks is a numba
``prange``; every output depends on its own point only, so the results do not
depend on the number of threads.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from .._jit import jit

BLOCK = 256  # points per block: the scratch arrays (17 KiB) stay in L1

_OPTIONS = {"fastmath": False, "error_model": "numpy", "boundscheck": False, "nogil": True}
_INLINE = dict(_OPTIONS, inline="always")
_PARALLEL = dict(_OPTIONS, parallel=True)

# Perlin's gradient per hash & 15: the 12 cube edges, four of them repeated.
_GRADIENTS = (
    (1, 1, 0), (-1, 1, 0), (1, -1, 0), (-1, -1, 0),
    (1, 0, 1), (-1, 0, 1), (1, 0, -1), (-1, 0, -1),
    (0, 1, 1), (0, -1, 1), (0, 1, -1), (0, -1, -1),
    (1, 1, 0), (0, -1, 1), (-1, 1, 0), (0, -1, -1),
)  # fmt: skip


def _packed(axis: int) -> int:
    """One gradient component for all 16 hashes as 2-bit fields holding g + 1."""
    return sum((g[axis] + 1) << (2 * h) for h, g in enumerate(_GRADIENTS))


# ((_GX >> 2h) & 3) - 1 is exactly -1.0, 0.0 or 1.0: the same products g * x as a
# float table gives, without a memory load.
_GX, _GY, _GZ = _packed(0), _packed(1), _packed(2)
_INT64_LIMIT = 9.223372036854775808e18  # 2**63


@jit(**_INLINE)
def _cell(f):
    # floor(x) wrapped to 0..255; 0 for a NaN or beyond int64 (what numpy's
    # cast gave on x86: INT64_MIN & 255), where there is no noise left anyway.
    if -_INT64_LIMIT <= f < _INT64_LIMIT:
        return np.int64(f) & 255
    return np.int64(0)


@jit(**_INLINE)
def _fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


@jit(**_INLINE)
def _lerp(t, a, b):
    return a + t * (b - a)


@jit(**_INLINE)
def _grad(h, x, y, z):
    s = h << 1
    gx = np.float64(((_GX >> s) & 3) - 1)
    gy = np.float64(((_GY >> s) & 3) - 1)
    gz = np.float64(((_GZ >> s) & 3) - 1)
    return gx * x + gy * y + gz * z


@jit(**_INLINE)
def _clip(x, lo, hi):
    # As np.clip: a NaN and -0.0 pass through unchanged.
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@jit(**_INLINE)
def _noise_block(pts, start, count, freq, p, cells, frac, hashes, values, offset):
    """values[offset + j] = noise(pts[start + j] * freq) for j < count."""
    for j in range(count):
        x = pts[start + j, 0] * freq
        y = pts[start + j, 1] * freq
        z = pts[start + j, 2] * freq
        fx = np.floor(x)
        fy = np.floor(y)
        fz = np.floor(z)
        cells[0, j] = _cell(fx)
        cells[1, j] = _cell(fy)
        cells[2, j] = _cell(fz)
        frac[0, j] = x - fx
        frac[1, j] = y - fy
        frac[2, j] = z - fz
    for j in range(count):
        xi = cells[0, j]
        yi = cells[1, j]
        zi = cells[2, j]
        a = p[xi] + yi
        aa = p[a] + zi
        ab = p[a + 1] + zi
        b = p[xi + 1] + yi
        ba = p[b] + zi
        bb = p[b + 1] + zi
        hashes[0, j] = p[aa] & 15
        hashes[1, j] = p[ba] & 15
        hashes[2, j] = p[ab] & 15
        hashes[3, j] = p[bb] & 15
        hashes[4, j] = p[aa + 1] & 15
        hashes[5, j] = p[ba + 1] & 15
        hashes[6, j] = p[ab + 1] & 15
        hashes[7, j] = p[bb + 1] & 15
    for j in range(count):
        x = frac[0, j]
        y = frac[1, j]
        z = frac[2, j]
        u = _fade(x)
        v = _fade(y)
        w = _fade(z)
        x1 = x - 1.0
        y1 = y - 1.0
        z1 = z - 1.0
        values[offset + j] = _lerp(
            w,
            _lerp(
                v,
                _lerp(u, _grad(hashes[0, j], x, y, z), _grad(hashes[1, j], x1, y, z)),
                _lerp(u, _grad(hashes[2, j], x, y1, z), _grad(hashes[3, j], x1, y1, z)),
            ),
            _lerp(
                v,
                _lerp(u, _grad(hashes[4, j], x, y, z1), _grad(hashes[5, j], x1, y, z1)),
                _lerp(u, _grad(hashes[6, j], x, y1, z1), _grad(hashes[7, j], x1, y1, z1)),
            ),
        )


@jit(**_PARALLEL)
def perlin(pts, p, out):
    """out (n,) = improved noise at pts (n, 3) float64 with the doubled table p (512,) int32."""
    n = pts.shape[0]
    for k in prange((n + BLOCK - 1) // BLOCK):
        start = k * BLOCK
        cells = np.empty((3, BLOCK), np.int32)
        frac = np.empty((3, BLOCK), np.float64)
        hashes = np.empty((8, BLOCK), np.int32)
        _noise_block(pts, start, min(BLOCK, n - start), 1.0, p, cells, frac, hashes, out, start)


@jit(**_PARALLEL)
def fbm(pts, p, freqs, amps, norm, out):
    """out = clip(sum_i amps[i] * noise(pts * freqs[i]) / norm, -1, 1)."""
    n = pts.shape[0]
    for k in prange((n + BLOCK - 1) // BLOCK):
        start = k * BLOCK
        count = min(BLOCK, n - start)
        cells = np.empty((3, BLOCK), np.int32)
        frac = np.empty((3, BLOCK), np.float64)
        hashes = np.empty((8, BLOCK), np.int32)
        values = np.empty(BLOCK)
        total = np.zeros(BLOCK)
        for o in range(freqs.shape[0]):
            _noise_block(pts, start, count, freqs[o], p, cells, frac, hashes, values, 0)
            a = amps[o]
            for j in range(count):
                total[j] += a * values[j]
        for j in range(count):
            out[start + j] = _clip(total[j] / norm, -1.0, 1.0)


@jit(**_PARALLEL)
def hetero(pts, p, freqs, amps, shift, norm, out):
    """Heterogeneous multifractal (see fractal.hetero), shift = offset - 1."""
    n = pts.shape[0]
    for k in prange((n + BLOCK - 1) // BLOCK):
        start = k * BLOCK
        count = min(BLOCK, n - start)
        cells = np.empty((3, BLOCK), np.int32)
        frac = np.empty((3, BLOCK), np.float64)
        hashes = np.empty((8, BLOCK), np.int32)
        values = np.empty(BLOCK)
        h = np.empty(BLOCK)
        _noise_block(pts, start, count, freqs[0], p, cells, frac, hashes, h, 0)
        for o in range(1, freqs.shape[0]):
            _noise_block(pts, start, count, freqs[o], p, cells, frac, hashes, values, 0)
            a = amps[o]
            for j in range(count):
                w = _clip(h[j] + shift, 0.0, 1.0)
                h[j] = h[j] + a * w * values[j]
        for j in range(count):
            out[start + j] = _clip(h[j] / norm, -1.0, 1.0)


@jit(**_PARALLEL)
def ridged(pts, p, freqs, amps, offset, gain, denom, out):
    """Ridged multifractal (see fractal.ridged), denom = bound * sum(amps)."""
    n = pts.shape[0]
    for k in prange((n + BLOCK - 1) // BLOCK):
        start = k * BLOCK
        count = min(BLOCK, n - start)
        cells = np.empty((3, BLOCK), np.int32)
        frac = np.empty((3, BLOCK), np.float64)
        hashes = np.empty((8, BLOCK), np.int32)
        values = np.empty(BLOCK)
        weight = np.empty(BLOCK)
        result = np.zeros(BLOCK)
        for o in range(freqs.shape[0]):
            _noise_block(pts, start, count, freqs[o], p, cells, frac, hashes, values, 0)
            a = amps[o]
            for j in range(count):
                signal = offset - abs(values[j])
                signal = signal * signal
                if o > 0:
                    signal = signal * weight[j]
                weight[j] = _clip(signal * gain, 0.0, 1.0)
                result[j] += a * signal
        for j in range(count):
            out[start + j] = _clip(2.0 * result[j] / denom - 1.0, -1.0, 1.0)
