"""The mesh container and the pure array functions that shade it.

A mesh is either *indexed* (shared vertices, smooth normals, ``indices`` set) or
a *triangle soup* (``indices`` is None: every three consecutive vertices are one
triangle, each with the face normal, as in the paper's Figure 3, right).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .vectors import norm


@dataclass(frozen=True, eq=False)
class TriMesh:
    """A triangle mesh ready to write.

    positions: (n, 3) float32, local units.
    normals:   (n, 3) float32, unit length.
    colors:    (n, 3) float32 linear RGB in [0, 1], or None.
    indices:   (m, 3) uint32 into positions, or None for a triangle soup (n = 3 m).
    uvs:       (n, 2) float32 texture coordinates (glTF convention: v down), or None.
    welded:    for a soup, its indexed form if known: (points (p, 3) float32,
               faces (m, 3) uint32) with positions == points[faces].reshape(-1, 3);
               formats with per-face attributes (USD) write those instead of
               the corners, a third of the points. None otherwise.
    biome:     (n,) uint8 the biome index of each vertex (``scene.Biomes`` names
               them; a soup's three corners carry their face's), or None.
    flow:      (n,) float32 a river ribbon's corners: how far its cross-section is
               from its river's mouth along the flow, in planet radii (0 at the
               mouth; terrain/water.py), or None.
    """

    positions: np.ndarray
    normals: np.ndarray
    colors: np.ndarray | None = None
    indices: np.ndarray | None = None
    uvs: np.ndarray | None = None
    welded: tuple[np.ndarray, np.ndarray] | None = None
    biome: np.ndarray | None = None
    flow: np.ndarray | None = None

    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])

    @property
    def face_count(self) -> int:
        if self.indices is None:
            return self.vertex_count // 3
        return int(self.indices.shape[0])

    @cached_property
    def bounds(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(min, max) per axis of ``positions``, exact float32 values as floats.

        Computed once per mesh (a mesh is read-only), a column at a time: the
        axis-0 reduction of an (n, 3) array is three times slower.
        """
        if self.vertex_count == 0:
            return (), ()
        cols = [self.positions[:, k] for k in range(self.positions.shape[1])]
        return tuple(float(c.min()) for c in cols), tuple(float(c.max()) for c in cols)

    def triangles(self) -> np.ndarray:
        """Corner positions, (m, 3, 3) float32."""
        if self.indices is None:
            return self.positions.reshape(-1, 3, 3)
        return self.positions[self.indices]


def weld(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indexed form of a triangle soup: corners merged by equal float32 position.

    triangles: (m, 3, 3) float corners. Returns (vertices (v, 3) float32, faces
    (m, 3) int64). Positions are compared as numbers after rounding to float32
    (what the files hold), so 0.0 and -0.0 are one vertex and NaN corners stay
    apart. Vertices come sorted by (x, y, z): asset LODs record this order in
    their files, so it is part of their bytes.
    """
    corners = np.asarray(triangles, dtype=np.float32).reshape(-1, 3)
    vertices, inverse = unique_rows(corners)
    return vertices, inverse.reshape(-1, 3).astype(np.int64)


_SIGN = np.uint32(0x80000000)


def _ranks(keys: np.ndarray) -> np.ndarray:
    """(n,) intp: each of ``keys`` (n,) uint64's index among the sorted distinct
    keys, as ``np.unique(keys, return_inverse=True)[1]``: a sort and a binary
    search (numpy sorts integers by value far faster than it argsorts them)."""
    ordered = np.sort(keys)
    first = np.empty(len(ordered), bool)
    first[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=first[1:])
    return np.searchsorted(ordered[first], keys)


def unique_rows(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``values`` (n, k) float32, sorted, and each row's index
    among them: exactly ``np.unique(values, axis=0, return_inverse=True)``
    (rows compared as numbers, lexicographically), 5-10x faster.

    numpy sorts the rows as records of k floats; here each column's float32 bits
    become an unsigned key in the same order (sign bit flipped for positives,
    every bit for negatives) and the columns are ranked two at a time as uint64
    sorts. That order equals the floats' wherever equal numbers have equal bits:
    with a NaN or a -0.0 (equal to 0.0, other bits) in ``values`` this falls back
    to numpy's, so the result never differs. Returns ((d, k) float32, (n,) intp).
    """
    v = np.ascontiguousarray(values, dtype=np.float32)
    n, k = v.shape
    if n == 0 or k == 0 or not np.isfinite(v).all() or (np.signbit(v) & (v == 0)).any():
        distinct, inverse = np.unique(v, axis=0, return_inverse=True)
        return distinct, inverse.reshape(-1)
    bits = v.view(np.uint32)
    if n >= COMPILED_MIN_ROWS and k <= 4:
        # One kernel pass: the distinct rows by hashing the same ordered keys as
        # below, ranked by sorting the distinct rows alone.
        from .._native import geometry as kernels

        rank64, first = np.empty(n, np.int64), np.empty(n, np.int64)
        d = kernels.rank_rows(bits, rank64, first)
        return v[first[:d]], rank64.astype(np.intp, copy=False)
    keys = np.where(bits & _SIGN, ~bits, bits | _SIGN).astype(np.uint64)
    if k == 1:
        rank = _ranks(keys[:, 0])
    else:
        rank = _ranks((keys[:, 0] << 32) | keys[:, 1])
        for j in range(2, k):  # one sort per further column (k is 2 to 4 here)
            rank = _ranks((rank.astype(np.uint64) << 32) | keys[:, j])
    distinct = np.empty((int(rank.max()) + 1, k), np.float32)
    distinct[rank] = v  # equal rows have equal bits: any one of them stands for all
    return distinct, rank


def make_mesh(
    positions: np.ndarray,
    normals: np.ndarray,
    colors: np.ndarray | None = None,
    indices: np.ndarray | None = None,
    uvs: np.ndarray | None = None,
    welded: tuple[np.ndarray, np.ndarray] | None = None,
    biome: np.ndarray | None = None,
    flow: np.ndarray | None = None,
) -> TriMesh:
    """Build a TriMesh with the canonical dtypes, read-only arrays."""
    pos = np.ascontiguousarray(positions, dtype=np.float32)
    nrm = np.ascontiguousarray(normals, dtype=np.float32)
    col = None if colors is None else np.ascontiguousarray(colors, dtype=np.float32)
    idx = None if indices is None else np.ascontiguousarray(indices, dtype=np.uint32)
    uv = None if uvs is None else np.ascontiguousarray(uvs, dtype=np.float32)
    shared = None
    if welded is not None:
        if indices is not None:
            raise ValueError("only a triangle soup has a welded form")
        shared = (
            np.ascontiguousarray(welded[0], dtype=np.float32),
            np.ascontiguousarray(welded[1], dtype=np.uint32),
        )
        if shared[1].shape != (pos.shape[0] // 3, 3):
            raise ValueError(f"welded faces {shared[1].shape} do not fit {pos.shape[0]} corners")
    kind = None if biome is None else np.ascontiguousarray(biome, dtype=np.uint8)
    if kind is not None and kind.shape != (pos.shape[0],):
        raise ValueError(f"biome {kind.shape} does not fit {pos.shape[0]} vertices")
    down = None if flow is None else np.ascontiguousarray(flow, dtype=np.float32)
    if down is not None and down.shape != (pos.shape[0],):
        raise ValueError(f"flow {down.shape} does not fit {pos.shape[0]} vertices")
    for a in [pos, nrm, col, idx, uv, kind, down, *(shared or ())]:
        if a is not None:
            a.setflags(write=False)
    return TriMesh(pos, nrm, col, idx, uv, welded=shared, biome=kind, flow=down)


def with_biome(mesh: TriMesh, biome: np.ndarray) -> TriMesh:
    """``mesh`` with ``biome`` (n,) uint8 per vertex (TriMesh.biome), read-only."""
    from dataclasses import replace

    kind = np.array(biome, dtype=np.uint8)
    if kind.shape != (mesh.vertex_count,):
        raise ValueError(f"biome {kind.shape} does not fit {mesh.vertex_count} vertices")
    kind.setflags(write=False)
    return replace(mesh, biome=kind)


# The compiled kernels (planetbake/_native) serve many float64 rows, the bake's
# case; the numpy formulas below serve small arrays and other dtypes and shapes,
# with the same bits (tests/test_native.py holds the kernels to them).
COMPILED_MIN_ROWS = 4096


def _is_rows(v: object, width: int | None = 3) -> bool:
    """Whether ``v`` is a float64 (n, width) array (any width if None)."""
    return (
        isinstance(v, np.ndarray)
        and v.dtype == np.float64
        and v.ndim == 2
        and (width is None or v.shape[1] == width)
    )


def _compiled(v: object, rows: int) -> bool:
    """Whether to use the kernels: float64 (n, 3) ``v`` and at least COMPILED_MIN_ROWS rows."""
    return rows >= COMPILED_MIN_ROWS and _is_rows(v)


def normalize(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (n, 3) scaled to unit length (zero rows stay zero)."""
    v = np.ascontiguousarray(v)
    if _compiled(v, len(v)):
        out = np.empty(v.shape, dtype=np.float64)
        from .._native import geometry as kernels

        kernels.normalize_rows(v, out)
        return out
    length = norm(v)  # in v's dtype, summed as the kernel sums
    length[length == 0] = 1.0
    return v / length[:, None]


def face_rows(corners: np.ndarray) -> np.ndarray | None:
    """The rows (m, k) of corner rows (3m, k) that are equal on each face's three
    corners (compared as numbers, as ``==``), else None: a flat-shaded soup's
    normals and face colours, written once per face. float32 in, float32 out."""
    corners = np.ascontiguousarray(corners, dtype=np.float32)
    m, k = corners.shape[0] // 3, corners.shape[1]
    if m >= COMPILED_MIN_ROWS and corners.shape[0] == 3 * m:
        from .._native import geometry as kernels

        out = np.empty((m, k), dtype=np.float32)
        return out if kernels.face_rows(corners, out) else None
    c = corners.reshape(-1, 3, k)
    same = np.array_equal(c[:, 0], c[:, 1]) and np.array_equal(c[:, 0], c[:, 2])
    return np.ascontiguousarray(c[:, 0]) if same else None


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals (m, 3) of triangles ``faces`` (m, 3) over ``vertices`` (n, 3).

    Counter-clockwise corners give the outward normal.
    """
    if _compiled(vertices, len(faces)):
        out = np.empty((len(faces), 3), dtype=np.float64)
        idx = np.ascontiguousarray(faces, dtype=np.int64)
        from .._native import geometry as kernels

        kernels.face_normals_rows(np.ascontiguousarray(vertices), idx, out)
        return out
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return normalize(np.cross(b - a, c - a))


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (n, 3) float64 of an indexed mesh.

    vertices: (n, 3) float; faces: (m, 3) int. Each vertex sums the cross
    products (b - a) x (c - a) (twice the area, along the normal) of its faces,
    corner 0 of every face first, then corners 1 and 2, as three bincounts would.
    """
    if _compiled(vertices, len(faces)) and len(vertices) >= COMPILED_MIN_ROWS:
        # The sums and normalize below in one kernel (normalize takes its kernel
        # path from COMPILED_MIN_ROWS rows on: the same bits).
        out = np.empty((len(vertices), 3), dtype=np.float64)
        from .._native import geometry as kernels

        kernels.vertex_normals_rows(
            np.ascontiguousarray(vertices), np.ascontiguousarray(faces, dtype=np.int64), out
        )
        return out
    if _compiled(vertices, len(faces)):
        sums = np.zeros((3, len(vertices), 3), dtype=np.float64)
        idx = np.ascontiguousarray(faces, dtype=np.int64)
        from .._native import geometry as kernels

        kernels.vertex_normal_sums(np.ascontiguousarray(vertices), idx, sums)
        return normalize((sums[0] + sums[1]) + sums[2])
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    weighted = np.cross(b - a, c - a)  # length = 2 * area
    out = np.zeros_like(vertices)
    for k in range(3):  # three corners, not a loop over vertices
        for axis in range(3):
            out[:, axis] += np.bincount(faces[:, k], weighted[:, axis], minlength=len(vertices))
    return normalize(out)


def flat_shade(
    vertices: np.ndarray, faces: np.ndarray, vertex_values: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Unshare vertices so every triangle carries its own face normal.

    vertices: (n, 3) float; faces: (m, 3) int; vertex_values: optional (n, k)
    per-vertex data (colours) carried to the corners.
    Returns (positions (3m, 3), normals (3m, 3), values (3m, k) or None).
    """
    compiled = _compiled(vertices, len(faces))
    if compiled and (vertex_values is None or _is_rows(vertex_values, None)):
        v = np.ascontiguousarray(vertices)
        idx = np.ascontiguousarray(faces, dtype=np.int64)
        vals = np.zeros((len(v), 0)) if vertex_values is None else vertex_values
        vals = np.ascontiguousarray(vals)
        m = len(idx)
        positions = np.empty((3 * m, 3), dtype=np.float64)
        normals = np.empty((3 * m, 3), dtype=np.float64)
        values = np.empty((3 * m, vals.shape[1]), dtype=np.float64)
        from .._native import geometry as kernels

        kernels.soup_rows(v, idx, vals, np.zeros((m, 0)), positions, normals, values)
        return positions, normals, None if vertex_values is None else values
    flat_idx = faces.reshape(-1)
    positions = vertices[flat_idx]
    normals = np.repeat(face_normals(vertices, faces), 3, axis=0)
    return positions, normals, None if vertex_values is None else vertex_values[flat_idx]


def flat_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    vertex_colors: np.ndarray | None = None,
    face_colors: np.ndarray | None = None,
) -> TriMesh:
    """The flat-shaded triangle soup of an indexed mesh, as a TriMesh.

    vertices: (n, 3) float64; faces: (m, 3) int; colours, at most one of
    vertex_colors (n, 3) carried to each corner or face_colors (m, 3) given
    to the face's three corners. The same bits as
    ``make_mesh(*flat_shade(vertices, faces, vertex_colors))`` (face colours
    repeated), without the float64 soup in between: one pass writes the
    float32 arrays, 36 to 48 bytes per corner instead of three times that.
    The mesh keeps its indexed form as ``welded``.
    """
    if vertex_colors is not None and face_colors is not None:
        raise ValueError("give vertex_colors or face_colors, not both")
    values = [np.zeros((len(vertices), 0)), np.zeros((len(faces), 0))]
    given = vertex_colors if vertex_colors is not None else face_colors
    if given is not None:
        values[vertex_colors is None] = np.ascontiguousarray(given)
    if not (_compiled(vertices, len(faces)) and all(_is_rows(v, None) for v in values)):
        pos, nrm, col = flat_shade(vertices, faces, vertex_colors)
        if face_colors is not None:
            col = np.repeat(face_colors, 3, axis=0)
        return make_mesh(pos, nrm, col, welded=(vertices, faces))
    m = len(faces)
    width = values[0].shape[1] + values[1].shape[1]
    positions = np.empty((3 * m, 3), dtype=np.float32)
    normals = np.empty((3 * m, 3), dtype=np.float32)
    colors = np.empty((3 * m, width), dtype=np.float32)
    idx = np.ascontiguousarray(faces, dtype=np.int64)
    from .._native import geometry as kernels

    kernels.soup_rows(
        np.ascontiguousarray(vertices), idx, values[0], values[1], positions, normals, colors
    )
    return make_mesh(positions, normals, colors if width else None, welded=(vertices, idx))
