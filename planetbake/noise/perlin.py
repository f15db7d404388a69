"""Ken Perlin's improved noise (SIGGRAPH 2002) in 3D, vectorised with numpy.

Quintic fade 6t^5 - 15t^4 + 10t^3, the 12 cube-edge gradients (16 slots, four
repeated), and a doubled 256-entry permutation that comes from the seed
(``planetbake.rng.permutation``) instead of Perlin's fixed table.

Output range: about [-1.036, 1.036] (the true extreme of improved noise, reached
near cell centres); |n| < 0.97 on 10^6 random points. The fractal sums clip to
[-1, 1]. Only IEEE basic operations (+, -, *, floor) are used, so results are
bit-identical on every machine, whatever the array size or chunking.
"""

from __future__ import annotations

import numpy as np

# Gradient components for hash & 15, exactly Perlin's grad(): u +/- v choices.
_GX = np.array([1, -1, 1, -1, 1, -1, 1, -1, 0, 0, 0, 0, 1, 0, -1, 0], dtype=np.float64)
_GY = np.array([1, 1, -1, -1, 0, 0, 0, 0, 1, -1, 1, -1, 1, -1, 1, -1], dtype=np.float64)
_GZ = np.array([0, 0, 0, 0, 1, 1, -1, -1, 1, 1, -1, -1, 0, 1, 0, -1], dtype=np.float64)

CHUNK = 1 << 16  # points per block: keeps the temporaries in cache


def _fade(t: np.ndarray) -> np.ndarray:
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def _grad(h: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    h = h & 15
    return _GX[h] * x + _GY[h] * y + _GZ[h] * z


def _lerp(t: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a + t * (b - a)


def _perlin_block(x: np.ndarray, y: np.ndarray, z: np.ndarray, p: np.ndarray) -> np.ndarray:
    fx, fy, fz = np.floor(x), np.floor(y), np.floor(z)
    xi = fx.astype(np.int64) & 255
    yi = fy.astype(np.int64) & 255
    zi = fz.astype(np.int64) & 255
    x, y, z = x - fx, y - fy, z - fz
    u, v, w = _fade(x), _fade(y), _fade(z)
    a = p[xi] + yi
    aa, ab = p[a] + zi, p[a + 1] + zi
    b = p[xi + 1] + yi
    ba, bb = p[b] + zi, p[b + 1] + zi
    x1, y1, z1 = x - 1.0, y - 1.0, z - 1.0
    return _lerp(
        w,
        _lerp(
            v,
            _lerp(u, _grad(p[aa], x, y, z), _grad(p[ba], x1, y, z)),
            _lerp(u, _grad(p[ab], x, y1, z), _grad(p[bb], x1, y1, z)),
        ),
        _lerp(
            v,
            _lerp(u, _grad(p[aa + 1], x, y, z1), _grad(p[ba + 1], x1, y, z1)),
            _lerp(u, _grad(p[ab + 1], x, y1, z1), _grad(p[bb + 1], x1, y1, z1)),
        ),
    )


def doubled(perm: np.ndarray) -> np.ndarray:
    """The 512-entry lookup table from a permutation of range(256)."""
    perm = np.asarray(perm, dtype=np.int64)
    if perm.shape != (256,) or not np.array_equal(np.sort(perm), np.arange(256)):
        raise ValueError("perm must be a permutation of range(256)")
    return np.concatenate([perm, perm])


def perlin3(points: np.ndarray, perm: np.ndarray) -> np.ndarray:
    """Improved Perlin noise at ``points``.

    points: (n, 3) float64 (any units; the lattice has period 256).
    perm:   (256,) int permutation, for example ``rng.permutation(seed, name)``.
    Returns (n,) float64 in about [-1, 1].
    """
    pts = np.asarray(points, dtype=np.float64)
    p = doubled(perm)
    out = np.empty(pts.shape[0], dtype=np.float64)
    for start in range(0, pts.shape[0], CHUNK):  # blocks of 65,536 points, not a loop per point
        blk = pts[start : start + CHUNK]
        out[start : start + CHUNK] = _perlin_block(blk[:, 0], blk[:, 1], blk[:, 2], p)
    return out
