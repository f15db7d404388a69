"""Node and instance transforms: quaternions to matrices, T * R * S, points moved."""

from __future__ import annotations

import numpy as np


def quat_matrices(q: np.ndarray) -> np.ndarray:
    """(k, 3, 3) rotation matrices of (k, 4) xyzw quaternions (normalised first)."""
    q = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-30)
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def local_matrix(node: dict) -> np.ndarray:
    """(4, 4) float64 local transform of a (validated) node: ``matrix`` (column-major)
    or T * R * S."""
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
    out = np.eye(4)
    rotation = np.asarray(node.get("rotation", [0, 0, 0, 1]), dtype=np.float64)
    scale = np.asarray(node.get("scale", [1, 1, 1]), dtype=np.float64)
    out[:3, :3] = quat_matrices(rotation[None])[0] * scale[None, :]
    out[:3, 3] = node.get("translation", [0, 0, 0])
    return out


def transform_points(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(n, 3) float64 points ``points`` (n, 3) under the (4, 4) ``matrix``."""
    p = np.asarray(points, dtype=np.float64)
    return p @ matrix[:3, :3].T + matrix[:3, 3]
