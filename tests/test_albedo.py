"""The albedo bake (planetbake/texturing/albedo.py), tested by what it is for: the
image, sampled at each face's UVs, shows the colour the mesh had there."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from planetbake.color import linear_to_srgb8
from planetbake.geometry.icosphere import icosphere
from planetbake.texturing.albedo import bake_albedo, dilate, rasterize

SIZE = 256


def _sphere_with_position_colours(level: int = 3):
    """(vertices (n, 3), faces (m, 3), corner colours (m, 3, 3)): linear colour a
    smooth function of position, so up, down, left and right all differ."""
    s = icosphere(level)
    v = np.asarray(s.vertices, dtype=np.float64)
    f = np.asarray(s.faces, dtype=np.int64)
    rgb = 0.5 + 0.4 * v  # x -> red, y -> green, z -> blue
    return v, f, rgb[f]


@pytest.fixture(scope="module")
def baked():
    v, f, corner_rgb = _sphere_with_position_colours()
    mesh, png = bake_albedo(v, f, corner_rgb, SIZE)
    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int64)
    return v, f, corner_rgb, mesh, image


def test_image_at_each_face_uv_shows_the_face_colour(baked) -> None:
    v, f, corner_rgb, mesh, image = baked
    assert image.shape == (SIZE, SIZE, 3)
    # The baked mesh is a soup in the input's face order: 3 corners per face.
    assert mesh.indices is None and mesh.face_count == len(f)
    tri = mesh.positions.reshape(-1, 3, 3)
    assert np.allclose(tri, v[f], atol=1e-6)
    uv = mesh.uvs.reshape(-1, 3, 2).mean(axis=1)  # each face's centroid, glTF uv (v down)
    col, row = np.floor(uv * SIZE).astype(np.int64).T  # row 0 is the image's top: v = 0
    got = image[np.clip(row, 0, SIZE - 1), np.clip(col, 0, SIZE - 1)]
    want = linear_to_srgb8(corner_rgb.mean(axis=1)).astype(np.int64)
    err = np.abs(got - want).max(axis=1)
    # A texel's centre is within half a texel of the centroid: the colour field
    # changes by a few levels across that at most.
    assert np.percentile(err, 99) <= 6, np.percentile(err, [50, 99, 100])
    assert err.max() <= 24


def test_rasterize_puts_small_v_at_the_top_rows() -> None:
    # One triangle in the upper-left quarter of uv space (u, v < 0.5, v down).
    tri_uv = np.array([[[0.05, 0.05], [0.45, 0.05], [0.05, 0.45]]])
    rgb = np.ones((1, 3, 3))
    img, covered = rasterize(tri_uv, rgb, 64)
    rows, cols = np.nonzero(covered)
    assert rows.size > 100
    assert rows.max() < 32 and cols.max() < 32
    # Its right angle is at the top left: row 3 is wider than row 28.
    assert covered[3].sum() > covered[28].sum() > 0
    assert np.allclose(img[covered], 1.0)


def test_rasterize_interpolates_corner_colours() -> None:
    tri_uv = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]])
    rgb = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]])
    img, covered = rasterize(tri_uv, rgb, 32)
    # The texel at column x, row y (centre (x + .5, y + .5) / 32) has weights
    # 1 - u - v, u, v for the three corners.
    y, x = 4, 20
    u, w = (x + 0.5) / 32, (y + 0.5) / 32
    assert covered[y, x]
    assert np.allclose(img[y, x], [1 - u - w, u, w])
    assert not covered[31, 31]  # beyond the hypotenuse


def test_dilate_fills_borders_and_keeps_painted_texels() -> None:
    img = np.zeros((16, 16, 3))
    covered = np.zeros((16, 16), dtype=bool)
    img[6:10, 6:10] = 0.25
    covered[6:10, 6:10] = True
    out = dilate(img, covered, steps=2)
    assert np.array_equal(out[covered], img[covered])
    assert np.allclose(out[4:12, 6:10], 0.25)  # two texels grown up and down
    assert np.array_equal(out[0, 0], [0.0, 0.0, 0.0])  # too far to be reached


def test_linear_to_srgb8_known_values() -> None:
    got = linear_to_srgb8(np.array([0.0, 0.0031308, 0.2158605, 0.5, 1.0, 2.0, -1.0]))
    assert got.tolist() == [0, 10, 128, 188, 255, 255, 0]
