"""Numba kernels behind ``geometry.mesh``'s normals and flat shading; imported on first use.

Bit-identical to the numpy formulas in mesh.py, which serve small arrays and
which the tests compare against: the same IEEE basic operations in the same
order, compiled without fastmath. Bounds checked: a bad face index raises
IndexError, as numpy's indexing does.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit

_OPTIONS = {"fastmath": False, "error_model": "numpy", "boundscheck": True}
_INLINE = dict(_OPTIONS, inline="always")


@jit(**_INLINE)
def _unit(x, y, z):
    # x*x + z*z + y*y is the order numpy's einsum("ij,ij->i") sums three
    # products in on x86-64 (AVX2 and AVX-512), so both paths give the same
    # bits. A zero row stays zero.
    length = np.sqrt(x * x + z * z + y * y)
    if length == 0.0:
        length = 1.0
    return x / length, y / length, z / length


@jit(**_INLINE)
def _area_vector(vertices, faces, i):
    # np.cross(b - a, c - a) of face i: twice its area, along its normal.
    a, b, c = faces[i, 0], faces[i, 1], faces[i, 2]
    ux = vertices[b, 0] - vertices[a, 0]
    uy = vertices[b, 1] - vertices[a, 1]
    uz = vertices[b, 2] - vertices[a, 2]
    wx = vertices[c, 0] - vertices[a, 0]
    wy = vertices[c, 1] - vertices[a, 1]
    wz = vertices[c, 2] - vertices[a, 2]
    return uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx


@jit(**_OPTIONS)
def normalize_rows(v, out):
    """out[i] = v[i] / |v[i]| for (n, 3) rows."""
    for i in range(v.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = _unit(v[i, 0], v[i, 1], v[i, 2])


@jit(**_INLINE)
def _rows_less(keys, a, b):
    for j in range(keys.shape[1]):
        if keys[a, j] != keys[b, j]:
            return keys[a, j] < keys[b, j]
    return False


@jit(**_OPTIONS)
def rank_rows(bits, rank, first):
    """Each row of float32 rows' bits (n, k) uint32 (no NaN, no -0.0): its index among
    the distinct rows sorted as numbers, lexicographically, in rank (n,); first[r] a
    row of rank r; the number of distinct rows. Found by hashing the rows' ordered
    keys, ranked by a merge sort of the distinct rows."""
    n, k = bits.shape
    keys = np.empty((n, k), np.uint32)
    for i in range(n):
        for j in range(k):
            b = bits[i, j]
            keys[i, j] = ~b if b & np.uint32(0x80000000) else b | np.uint32(0x80000000)
    size = 2
    while size < 2 * n:
        size <<= 1
    mask = size - 1
    slots = np.full(size, -1, np.int64)
    row_of = np.empty(max(n, 1), np.int64)
    d = 0
    for i in range(n):
        h = np.uint64(0x9E3779B97F4A7C15)
        for j in range(k):
            h = (h ^ np.uint64(keys[i, j])) * np.uint64(0x100000001B3)
        h ^= h >> np.uint64(29)
        s = np.int64(h & np.uint64(mask))
        while True:
            g = slots[s]
            if g < 0:
                slots[s] = d
                row_of[d] = i
                rank[i] = d
                d += 1
                break
            same = True
            for j in range(k):
                if keys[row_of[g], j] != keys[i, j]:
                    same = False
                    break
            if same:
                rank[i] = g
                break
            s = (s + 1) & mask
    order = np.arange(max(d, 1), dtype=np.int64)
    spare = np.empty(max(d, 1), np.int64)
    width = 1
    while width < d:
        for lo in range(0, d, 2 * width):
            mid = min(lo + width, d)
            hi = min(lo + 2 * width, d)
            a, b, o = lo, mid, lo
            while a < mid and b < hi:
                if _rows_less(keys, row_of[order[b]], row_of[order[a]]):
                    spare[o] = order[b]
                    b += 1
                else:
                    spare[o] = order[a]
                    a += 1
                o += 1
            while a < mid:
                spare[o] = order[a]
                a += 1
                o += 1
            while b < hi:
                spare[o] = order[b]
                b += 1
                o += 1
        order, spare = spare, order
        width *= 2
    for r in range(d):
        spare[order[r]] = r
        first[r] = row_of[order[r]]
    for i in range(n):
        rank[i] = spare[rank[i]]
    return d


@jit(**_OPTIONS)
def face_rows(corners, out):
    """Whether every face's three corner rows of corners (3m, k) are equal (as numbers),
    out (m, k) holding corner 0's rows as far as they are (all of them when True)."""
    k = corners.shape[1]
    for i in range(corners.shape[0] // 3):
        for j in range(k):
            a = corners[3 * i, j]
            if not (a == corners[3 * i + 1, j] and a == corners[3 * i + 2, j]):
                return False
            out[i, j] = a
    return True


@jit(**_OPTIONS)
def face_normals_rows(vertices, faces, out):
    """out[i] = normalize(np.cross(b - a, c - a)) of face i."""
    for i in range(faces.shape[0]):
        x, y, z = _area_vector(vertices, faces, i)
        out[i, 0], out[i, 1], out[i, 2] = _unit(x, y, z)


@jit(**_OPTIONS)
def soup_rows(vertices, faces, vertex_values, face_values, positions, normals, corner_values):
    """Row 3i + k of the soup: vertices[faces[i, k]], face normal i, then
    vertex_values[faces[i, k]] and face_values[i] side by side. The outputs are
    float64 (flat_shade) or float32 (flat_mesh, the arrays make_mesh keeps)."""
    kv = vertex_values.shape[1]
    for i in range(faces.shape[0]):
        x, y, z = _area_vector(vertices, faces, i)
        nx, ny, nz = _unit(x, y, z)
        for k in range(3):
            j = 3 * i + k
            v = faces[i, k]
            positions[j, 0] = vertices[v, 0]
            positions[j, 1] = vertices[v, 1]
            positions[j, 2] = vertices[v, 2]
            normals[j, 0] = nx
            normals[j, 1] = ny
            normals[j, 2] = nz
            for c in range(kv):
                corner_values[j, c] = vertex_values[v, c]
            for c in range(face_values.shape[1]):
                corner_values[j, kv + c] = face_values[i, c]


@jit(**_OPTIONS)
def vertex_normal_sums(vertices, faces, sums):
    """sums[k, v] += the area vector of every face whose corner k is v, in face
    order from 0.0: what np.bincount(faces[:, k], weights) adds, bit for bit."""
    for k in range(3):
        for i in range(faces.shape[0]):
            x, y, z = _area_vector(vertices, faces, i)
            v = faces[i, k]
            sums[k, v, 0] += x
            sums[k, v, 1] += y
            sums[k, v, 2] += z


@jit(**_OPTIONS)
def vertex_normals_rows(vertices, faces, out):
    """out[v] = the unit of (sums[0, v] + sums[1, v]) + sums[2, v] with ``vertex_normal_sums``'
    three sums: mesh.vertex_normals' formula in one call, without its (n, 3) temporaries."""
    n = vertices.shape[0]
    sums = np.zeros((3, n, 3))
    vertex_normal_sums(vertices, faces, sums)
    for i in range(n):
        x = (sums[0, i, 0] + sums[1, i, 0]) + sums[2, i, 0]
        y = (sums[0, i, 1] + sums[1, i, 1]) + sums[2, i, 1]
        z = (sums[0, i, 2] + sums[1, i, 2]) + sums[2, i, 2]
        out[i, 0], out[i, 1], out[i, 2] = _unit(x, y, z)
