"""The mesh container and the pure array functions that shade it.

A mesh is either *indexed* (shared vertices, smooth normals, ``indices`` set) or
a *triangle soup* (``indices`` is None: every three consecutive vertices are one
triangle, each with the face normal, as in the paper's Figure 3, right).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class TriMesh:
    """A triangle mesh ready to write.

    positions: (n, 3) float32, local units.
    normals:   (n, 3) float32, unit length.
    colors:    (n, 3) float32 linear RGB in [0, 1], or None.
    indices:   (m, 3) uint32 into positions, or None for a triangle soup (n = 3 m).
    uvs:       (n, 2) float32 texture coordinates (glTF convention: v down), or None.
    """

    positions: np.ndarray
    normals: np.ndarray
    colors: np.ndarray | None = None
    indices: np.ndarray | None = None
    uvs: np.ndarray | None = None

    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])

    @property
    def face_count(self) -> int:
        if self.indices is None:
            return self.vertex_count // 3
        return int(self.indices.shape[0])

    def triangles(self) -> np.ndarray:
        """Corner positions, (m, 3, 3) float32."""
        if self.indices is None:
            return self.positions.reshape(-1, 3, 3)
        return self.positions[self.indices]


def make_mesh(
    positions: np.ndarray,
    normals: np.ndarray,
    colors: np.ndarray | None = None,
    indices: np.ndarray | None = None,
    uvs: np.ndarray | None = None,
) -> TriMesh:
    """Build a TriMesh with the canonical dtypes, read-only arrays."""
    arrays = [
        np.ascontiguousarray(positions, dtype=np.float32),
        np.ascontiguousarray(normals, dtype=np.float32),
        None if colors is None else np.ascontiguousarray(colors, dtype=np.float32),
        None if indices is None else np.ascontiguousarray(indices, dtype=np.uint32),
        None if uvs is None else np.ascontiguousarray(uvs, dtype=np.float32),
    ]
    for a in arrays:
        if a is not None:
            a.setflags(write=False)
    return TriMesh(*arrays)


def normalize(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (n, 3) scaled to unit length (zero rows stay zero)."""
    length = np.sqrt(np.einsum("ij,ij->i", v, v))
    length[length == 0] = 1.0
    return v / length[:, None]


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals (m, 3) of triangles ``faces`` (m, 3) over ``vertices`` (n, 3).

    Counter-clockwise corners give the outward normal.
    """
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return normalize(np.cross(b - a, c - a))


def flat_shade(
    vertices: np.ndarray, faces: np.ndarray, vertex_values: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Unshare vertices so every triangle carries its own face normal.

    vertices: (n, 3) float; faces: (m, 3) int; vertex_values: optional (n, k)
    per-vertex data (colours) carried to the corners.
    Returns (positions (3m, 3), normals (3m, 3), values (3m, k) or None).
    """
    flat_idx = faces.reshape(-1)
    positions = vertices[flat_idx]
    normals = np.repeat(face_normals(vertices, faces), 3, axis=0)
    values = None if vertex_values is None else vertex_values[flat_idx]
    return positions, normals, values
