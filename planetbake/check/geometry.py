"""Geometry checks as pure array functions: manifoldness, orientation,
degenerate and non-finite triangles, LOD nesting, and the planet's surface radius
under a direction (for instances).

Triangles are (m, 3, 3) float arrays of corners in the mesh's own space, the
planet's centre at the origin. Every function returns plain numbers or masks;
the callers turn them into findings. ``weld`` (re-exported here for them) is
``geometry.mesh.weld``, the one the asset LODs use; no check depends on its
vertex order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..assets.placement import surface_point
from ..geometry.mesh import weld


@dataclass(frozen=True)
class EdgeReport:
    """Edge usage of a welded mesh.

    boundary: undirected edges used by one face (holes); non_manifold: by more than
    two; misoriented: used twice in the same direction (a neighbour flipped);
    euler: V - E + F (2 for a closed surface of genus 0).
    """

    boundary: np.ndarray  # (b, 2) vertex pairs
    non_manifold: np.ndarray
    misoriented: np.ndarray
    euler: int

    @property
    def closed_manifold(self) -> bool:
        return not (len(self.boundary) or len(self.non_manifold) or len(self.misoriented))


def edges(faces: np.ndarray, vertex_count: int) -> EdgeReport:
    """Edge usage of ``faces`` (m, 3) over ``vertex_count`` vertices."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    directed = directed[directed[:, 0] != directed[:, 1]]  # collapsed edges: degenerate check
    lo, hi = directed.min(axis=1), directed.max(axis=1)
    undirected = lo * vertex_count + hi
    keys, inverse, counts = np.unique(undirected, return_inverse=True, return_counts=True)
    forward = (directed[:, 0] == lo).astype(np.int64)
    forward_counts = np.bincount(inverse, forward, minlength=len(keys))
    pairs = np.stack([keys // vertex_count, keys % vertex_count], axis=1)
    misoriented = (counts == 2) & (forward_counts != 1)
    faces_alive = faces[
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])
    ]
    used = np.unique(faces_alive)
    return EdgeReport(
        boundary=pairs[counts == 1],
        non_manifold=pairs[counts > 2],
        misoriented=pairs[misoriented],
        euler=int(len(used) - len(keys) + len(faces_alive)),
    )


def non_finite_rows(a: np.ndarray) -> np.ndarray:
    """Indices of rows of ``a`` (n, k) holding NaN or infinity."""
    return np.flatnonzero(~np.isfinite(a).all(axis=1))


def degenerate_faces(triangles: np.ndarray) -> np.ndarray:
    """Indices of triangles with zero area in float32 (two equal corners or collinear);
    non-finite triangles are left to ``non_finite_rows``."""
    t = triangles.astype(np.float64)
    area2 = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    same = (
        (triangles[:, 0] == triangles[:, 1]).all(axis=1)
        | (triangles[:, 1] == triangles[:, 2]).all(axis=1)
        | (triangles[:, 2] == triangles[:, 0]).all(axis=1)
    )
    finite = np.isfinite(t).all(axis=(1, 2))
    return np.flatnonzero(finite & (same | (area2 == 0.0)))


def inward_faces(triangles: np.ndarray) -> np.ndarray:
    """Indices of triangles wound clockwise seen from outside, i.e. facing the centre.

    For a surface over a sphere (every point reached by a ray from the centre
    once), counter-clockwise corners a, b, c have det(a, b, c) > 0, however the
    terrain is displaced; a flipped triangle has det < 0.
    """
    t = triangles.astype(np.float64)
    det = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2]))
    finite = np.isfinite(det)
    return np.flatnonzero(finite & (det < 0))


def signed_volume(triangles: np.ndarray) -> float:
    """Enclosed volume of a closed mesh, positive when its faces point outwards."""
    t = triangles.astype(np.float64)
    det = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2]))
    return float(det[np.isfinite(det)].sum() / 6.0)


def normals_against_winding(triangles: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Indices of triangles whose NORMAL (m, 3, 3, corner normals) points against
    the face's winding (dot product with the geometric normal below zero at any
    corner)."""
    t = triangles.astype(np.float64)
    face = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    dots = np.einsum("ik,ijk->ij", face, normals.astype(np.float64))
    ok = np.isfinite(dots).all(axis=1) & (np.linalg.norm(face, axis=1) > 0)
    return np.flatnonzero(ok & (dots < 0).any(axis=1))


def smooth_normals_against(triangles: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Indices of triangles with a corner NORMAL (m, 3, 3) pointing away from the
    area-weighted normal of the faces around that corner's position (what smooth
    shading averages). Smooth normals on steep terrain may lean past a face's own
    normal; they never point against the average of their faces unless flipped."""
    t = triangles.astype(np.float64)
    verts, faces = weld(triangles)
    face = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])  # length = 2 * area
    ok = np.isfinite(face).all(axis=1)
    acc = np.zeros((len(verts), 3))
    for k in range(3):
        for axis in range(3):
            acc[:, axis] += np.bincount(faces[ok, k], face[ok, axis], minlength=len(verts))
    dots = np.einsum("ijk,ijk->ij", acc[faces], normals.astype(np.float64))
    return np.flatnonzero(ok & np.isfinite(dots).all(axis=1) & (dots < 0).any(axis=1))


def missing_vertices(coarse: np.ndarray, fine: np.ndarray) -> np.ndarray:
    """Indices of rows of ``coarse`` (n, 3) float32 found nowhere in ``fine`` (k, 3)."""

    def keys(a: np.ndarray) -> np.ndarray:
        a = np.ascontiguousarray(a, dtype=np.float32) + np.float32(0.0)
        return a.view(np.dtype((np.void, 12))).ravel()

    return np.flatnonzero(~np.isin(keys(coarse), keys(fine)))


def radii(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.asarray(points, dtype=np.float64), axis=-1)


# The ray-triangle tests one search of a file's faces may make (about ten seconds):
# a real bake needs a few dozen per ray; one face spanning the planet makes every face
# every ray's candidate, and the check says so instead of running for hours.
SEARCH_BUDGET = 1 << 27


def planet_shape(preset: Any) -> tuple[float, float, float, bool] | None:
    """(radius, max_deformation, sea radius, ocean enabled) of the preset a file
    records (glTF asset.extras.preset, USD customLayerData metadata's preset), in
    scene units; None when it records none or not these numbers."""
    try:
        radius = float(preset["planet"]["radius"])
        deform = float(preset["terrain"]["max_deformation"])
        sea = radius * (1.0 + float(preset["terrain"]["sea_level"]) * deform)
        ocean = bool(preset.get("ocean", {}).get("enabled", True))
    except (TypeError, KeyError, ValueError, AttributeError):
        return None
    if not all(np.isfinite((radius, deform, sea))) or radius <= 0:
        return None
    return radius, deform, sea, ocean


def ground_radius(triangles: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(k,) distance from the centre to the surface of ``triangles`` (F, 3, 3) along
    each direction (k, 3), or NaN where no face is hit; where several are (an
    overhang) the farthest. The ray's hit (``assets.placement.surface_point``): by
    descending the icosphere where the faces are one of its levels in its order
    (O(k * level): a planet's LOD0), else by the faces sorted into cells, at most
    SEARCH_BUDGET ray-triangle tests (``SearchBudgetError`` past them)."""
    if not len(directions):
        return np.zeros(0)
    count = len(triangles)
    level = next((k for k in range(16) if 20 * 4**k == count), None)
    points, _, _ = surface_point(triangles, directions, level=level, budget=SEARCH_BUDGET)
    return radii(points)
