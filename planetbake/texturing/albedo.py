"""Albedo bake: UV-unwrap a mesh with xatlas and paint its colours into a texture.

For engines that prefer textured materials to vertex colours. The unwrap runs
on the indexed (shared-vertex) mesh so xatlas can build large charts; the
baked mesh is flat-shaded again with per-corner UVs. Rasterisation is
vectorised over triangles grouped by the size of their texel bounding box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..color import linear_to_srgb8
from ..geometry.mesh import TriMesh, face_normals, make_mesh
from ..images import encode_png

PADDING = 2  # texels between charts; the dilation fills them


@dataclass(frozen=True, eq=False)
class Unwrap:
    """An xatlas unwrap of an indexed mesh.

    vmapping: (n',) int64, original vertex of each new vertex (seams split vertices).
    faces: (m, 3) int64 into the new vertices, same face order as the input.
    uvs: (n', 2) float64 in [0, 1], v down (glTF convention).
    """

    vmapping: np.ndarray
    faces: np.ndarray
    uvs: np.ndarray


def unwrap(vertices: np.ndarray, faces: np.ndarray, size: int) -> Unwrap:
    """xatlas charts packed for a ``size`` x ``size`` texture with padding.

    vertices: (n, 3) float; faces: (m, 3) int. xatlas is deterministic for the
    same input (checked in tests).
    """
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(
        np.ascontiguousarray(vertices, np.float32), np.ascontiguousarray(faces, np.uint32)
    )
    pack = xatlas.PackOptions()
    pack.resolution = int(size)
    pack.padding = PADDING
    atlas.generate(pack_options=pack)
    vmapping, new_faces, uvs = atlas[0]
    return Unwrap(vmapping.astype(np.int64), new_faces.astype(np.int64), uvs.astype(np.float64))


def rasterize(tri_uv: np.ndarray, tri_rgb: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Paint triangles into a ``size`` x ``size`` image, colours interpolated.

    tri_uv: (m, 3, 2) UVs in [0, 1] (v down); tri_rgb: (m, 3, 3) corner colours.
    Returns (image (size, size, 3) float64, covered (size, size) bool). A texel
    is painted when its centre lies inside a triangle (edges inclusive).
    """
    img = np.zeros((size, size, 3))
    covered = np.zeros((size, size), dtype=bool)
    p = tri_uv * size
    lo = np.floor(p.min(axis=1)).astype(np.int64)
    hi = np.ceil(p.max(axis=1)).astype(np.int64)
    extent = np.maximum((hi - lo).max(axis=1), 1)
    k = 1
    while True:
        sel = (
            np.nonzero((extent <= k) & (extent > k // 2))[0]
            if k > 1
            else np.nonzero(extent <= 1)[0]
        )
        if sel.size:
            _paint(p[sel], lo[sel], tri_rgb[sel], k, img, covered)
        if k >= extent.max():
            break
        k *= 2
    return img, covered


def _paint(p, lo, rgb, k, img, covered) -> None:
    """Triangles whose bounding box fits k x k texels, in batches of bounded size."""
    size = img.shape[0]
    grid = np.stack(np.meshgrid(np.arange(k), np.arange(k), indexing="xy"), -1).reshape(-1, 2)
    batch = max(1, (1 << 22) // (k * k))
    for s in range(0, p.shape[0], batch):  # batches of triangles, not one per triangle
        t, base, col = p[s : s + batch], lo[s : s + batch], rgb[s : s + batch]
        centre = base[:, None, :] + grid[None] + 0.5  # (T, k*k, 2) texel centres
        a, b, c = t[:, 0, None, :], t[:, 1, None, :], t[:, 2, None, :]

        def cross(o, u, v):
            return (u[..., 0] - o[..., 0]) * (v[..., 1] - o[..., 1]) - (u[..., 1] - o[..., 1]) * (
                v[..., 0] - o[..., 0]
            )

        area = cross(a, b, c)
        area = np.where(area == 0, 1e-30, area)
        w0 = cross(centre, b, c) / area
        w1 = cross(centre, c, a) / area
        w2 = 1.0 - w0 - w1
        eps = -1e-9
        inside = (w0 >= eps) & (w1 >= eps) & (w2 >= eps)
        x, y = centre[..., 0].astype(np.int64), centre[..., 1].astype(np.int64)
        inside &= (x >= 0) & (x < size) & (y >= 0) & (y < size)
        colour = w0[..., None] * col[:, None, 0] + w1[..., None] * col[:, None, 1]
        colour += w2[..., None] * col[:, None, 2]
        img[y[inside], x[inside]] = colour[inside]
        covered[y[inside], x[inside]] = True


def dilate(img: np.ndarray, covered: np.ndarray, steps: int = PADDING + 1) -> np.ndarray:
    """Grow painted texels outwards ``steps`` times (mean of painted 4-neighbours),
    so bilinear filtering and mip-maps at chart borders do not pull in black."""
    img, covered = img.copy(), covered.copy()
    for _ in range(steps):  # a few whole-image passes
        total = np.zeros_like(img)
        count = np.zeros(covered.shape)
        for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            src = np.roll(covered, (dy, dx), axis=(0, 1))
            total += np.roll(img * covered[..., None], (dy, dx), axis=(0, 1))
            count += src
        grow = ~covered & (count > 0)
        img[grow] = total[grow] / count[grow][:, None]
        covered |= grow
    return img


def bake_albedo(
    vertices: np.ndarray, faces: np.ndarray, corner_rgb: np.ndarray, size: int
) -> tuple[TriMesh, bytes]:
    """A flat-shaded, UV-mapped copy of a mesh and its albedo texture as PNG bytes.

    vertices: (n, 3) float positions; faces: (m, 3) int; corner_rgb: (m, 3, 3)
    linear colour at each face corner (equal corners for per-face colour).
    """
    uw = unwrap(vertices, faces, size)
    positions = np.asarray(vertices, dtype=np.float64)[uw.vmapping]
    img, covered = rasterize(uw.uvs[uw.faces], corner_rgb, size)
    png = encode_png(linear_to_srgb8(dilate(img, covered)))
    corners = uw.faces.reshape(-1)
    normals = np.repeat(face_normals(positions, uw.faces), 3, axis=0)
    mesh = make_mesh(positions[corners], normals, None, None, uw.uvs[corners])
    return mesh, png
