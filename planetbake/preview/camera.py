"""Cameras and framing for the preview: pure numpy, right-handed, +Y up, column vectors.

Angles are degrees. Yaw turns the camera around +Y (0 looks from +Z towards
the target, 90 from +X); pitch lifts it above the equator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..gltf.transforms import transform_points
from ..gltf.walk import Draw

# Distance to the bounding sphere: a little air around the planet.
FRAME_MARGIN = 1.08
# Key light in camera space (towards the light): upper left, in front.
CAMERA_LIGHT = (-0.55, 0.55, 0.65)
# Up to this many instanced vertices, framing looks at every one.
EXACT_BOUNDS_LIMIT = 4_000_000


@dataclass(frozen=True)
class View:
    """Matrices of one frame: view_proj (4, 4) float64, the eye (3,), the light (3,)
    unit vector towards the light in world space."""

    view_proj: np.ndarray
    eye: np.ndarray
    light: np.ndarray


def bounding_sphere(draws: list[Draw]) -> tuple[np.ndarray, float]:
    """(centre (3,), radius) of everything drawn, instances included (scene units)."""
    points = []
    for d in draws:
        if d.instances is None:
            points.append(transform_points(d.world, d.positions))
            continue
        # Every vertex of every copy while that is cheap, else the boxes' corners.
        local = d.positions
        if d.instances.count * len(local) > EXACT_BOUNDS_LIMIT:
            lo, hi = local.min(axis=0), local.max(axis=0)
            local = np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
        mats = d.world @ d.instances.matrices()  # (k, 4, 4)
        placed = np.einsum("kij,nj->kni", mats[:, :3, :3], local) + mats[:, None, :3, 3]
        points.append(placed.reshape(-1, 3))
    if not points:
        return np.zeros(3), 1.0
    allp = np.concatenate(points)
    centre = (allp.min(axis=0) + allp.max(axis=0)) / 2.0
    radius = float(np.linalg.norm(allp - centre, axis=1).max())
    return centre, max(radius, 1e-6)


def perspective(fov_y: float, aspect: float, near: float, far: float) -> np.ndarray:
    f = 1.0 / math.tan(math.radians(fov_y) / 2.0)
    return np.array(
        [
            [f / aspect, 0, 0, 0],
            [0, f, 0, 0],
            [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
            [0, 0, -1, 0],
        ]
    )


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    side = np.cross(forward, up)
    if np.linalg.norm(side) < 1e-9:  # looking straight up or down
        side = np.cross(forward, (0.0, 0.0, -1.0))
    side = side / np.linalg.norm(side)
    true_up = np.cross(side, forward)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = side, true_up, -forward
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def make_view(
    centre: np.ndarray,
    radius: float,
    *,
    yaw: float,
    pitch: float,
    distance: float | None,
    fov: float,
    aspect: float,
    light: tuple[float, float, float] | None,
) -> View:
    """The view of a sphere (centre, radius) from (yaw, pitch); distance None frames
    the sphere (it fills the narrower side of the image). light: world direction
    towards the light, or None for the camera's key light (turns with the camera)."""
    half = math.radians(fov) / 2.0
    narrow = min(half, math.atan(math.tan(half) * aspect))
    dist = distance if distance is not None else FRAME_MARGIN * radius / math.sin(narrow)
    y, p = math.radians(yaw), math.radians(pitch)
    offset = np.array([math.cos(p) * math.sin(y), math.sin(p), math.cos(p) * math.cos(y)])
    eye = np.asarray(centre, dtype=np.float64) + dist * offset
    view = look_at(eye, np.asarray(centre, dtype=np.float64))
    near = max(dist - radius * 1.5, dist * 1e-3)
    far = dist + radius * 1.5
    view_proj = perspective(fov, aspect, near, far) @ view
    if light is None:
        to_light = view[:3, :3].T @ np.asarray(CAMERA_LIGHT, dtype=np.float64)
    else:
        to_light = np.asarray(light, dtype=np.float64)
    norm = float(np.linalg.norm(to_light))
    to_light = to_light / norm if norm > 0 else np.array([0.0, 1.0, 0.0])
    return View(view_proj, eye, to_light)
