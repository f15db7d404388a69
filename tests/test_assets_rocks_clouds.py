"""Rocks, clouds and ring rocks: determinism, validity, shape contracts, LODs."""

from __future__ import annotations

import numpy as np
import pytest

from planetbake.assets import asset_lods, variants
from planetbake.assets._common import bounds, signed_volume
from planetbake.assets.clouds import CloudParams, cloud
from planetbake.assets.rocks import RingRockParams, RockParams, ring_rock, rock
from tests.test_assets_lod import assert_valid_mesh, mesh_hash

GENERATORS = {"rock": rock, "cloud": cloud, "ring_rock": ring_rock}


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_deterministic_and_seed_dependent(kind):
    fn = GENERATORS[kind]
    assert mesh_hash(fn(None, 3)) == mesh_hash(fn(None, 3))
    assert mesh_hash(fn(None, 3)) != mesh_hash(fn(None, 4))
    assert mesh_hash(fn(None, 3, variant=1)) != mesh_hash(fn(None, 3))
    assert len({mesh_hash(m) for m in variants(kind, 3, 5)}) == 5


@pytest.mark.parametrize("kind", sorted(GENERATORS))
@pytest.mark.parametrize("seed", range(4))
def test_valid_closed_outward(kind, seed):
    m = GENERATORS[kind](None, seed)
    assert_valid_mesh(m)
    assert signed_volume(m) > 0


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_every_lod_valid_and_outward(kind):
    chain = asset_lods(kind, 9, 0)
    assert chain[0].face_count > chain[1].face_count > chain[2].face_count
    for m in chain:
        assert_valid_mesh(m)
        assert signed_volume(m) > 0
    assert np.abs(bounds(chain[1]) - bounds(chain[0])).max() < 0.15


@pytest.mark.parametrize("seed", range(4))
def test_rock_flat_base_height_one_face_jitter(seed):
    p = RockParams()
    m = rock(p, seed)
    lo, hi = bounds(m)
    assert lo[1] == 0.0 and hi[1] == pytest.approx(1.0, abs=1e-6)
    assert abs(lo[0] + hi[0]) < 1e-5 and abs(lo[2] + hi[2]) < 1e-5  # centred
    # The base: faces lying in y = 0, facing straight down, with real area.
    n = m.normals[::3]
    tri = m.triangles()
    down = np.all(tri[:, :, 1] == 0.0, axis=1)
    assert down.sum() >= 3 and np.allclose(n[down], [0, -1, 0], atol=1e-6)
    # Flat shading with a per-face brightness jitter around the base colour.
    face_colors = m.colors[::3].astype(np.float64)
    ratio = face_colors / np.asarray(p.color)
    assert np.allclose(ratio, ratio[:, :1], atol=1e-5)  # one brightness per face
    assert ratio.min() >= 1 - p.color_jitter - 1e-5 and ratio.max() <= 1 + p.color_jitter + 1e-5
    assert np.unique(face_colors, axis=0).shape[0] > m.face_count // 2
    assert m.face_count == 320  # level 2


def test_rock_levels_and_squash():
    assert rock(RockParams(level=1), 0).face_count == 80
    flat = rock(RockParams(squash=(0.3, 0.3), base=0.0), 0)
    tall = rock(RockParams(squash=(1.2, 1.2), base=0.0), 0)
    width = lambda m: np.ptp(m.positions[:, [0, 2]], axis=0).max()  # noqa: E731
    assert width(flat) > 2 * width(tall)  # same height 1, so flatter means wider


@pytest.mark.parametrize("seed", range(4))
def test_cloud_shape(seed):
    p = CloudParams()
    m = cloud(p, seed)
    lo, hi = bounds(m)
    assert lo[1] == 0.0, "bottom clamped flat at y = 0"
    assert hi[0] - lo[0] == pytest.approx(1.0, abs=1e-6)
    assert abs(lo[0] + hi[0]) < 1e-6 and abs(lo[2] + hi[2]) < 1e-6
    assert hi[1] < 0.6 and hi[2] - lo[2] < hi[0] - lo[0]  # long along x
    bottom = np.all(m.triangles()[:, :, 1] == 0.0, axis=1)
    assert bottom.sum() >= 3
    assert m.colors.min() > 0.6, "white-ish"
    # Puff count: each puff is one level-1 icosphere (80 faces) before cleaning.
    assert 3 * 80 * 0.9 <= m.face_count <= 7 * 80


def test_cloud_puff_range():
    counts = {cloud(CloudParams(puffs=(3, 7)), s).face_count // 80 for s in range(20)}
    assert min(counts) >= 3 and max(counts) <= 7 and len(counts) >= 3
    assert cloud(CloudParams(puffs=(4, 4), level=0), 1).face_count <= 4 * 20


@pytest.mark.parametrize("seed", range(4))
def test_ring_rock_centred_unit_size(seed):
    m = ring_rock(None, seed)
    lo, hi = bounds(m)
    assert np.allclose(lo + hi, 0.0, atol=1e-6)
    assert (hi - lo).max() == pytest.approx(1.0, abs=1e-6)
    assert m.face_count == 80


def test_bad_params_raise():
    with pytest.raises(ValueError):
        RockParams(level=5)
    with pytest.raises(ValueError):
        RockParams(scrapes=(4, 2))
    with pytest.raises(ValueError):
        CloudParams(puffs=(0, 3))
    with pytest.raises(ValueError):
        RingRockParams(elongation=(0.5, 2.0))
