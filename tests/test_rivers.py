"""Rivers and lakes (issue 23 item 3, terrain/water.py, the preset's ``rivers``): lakes
flat at their spill levels inside their basins, rivers descending to the sea or a lake,
ribbons and lake surfaces in the files (roles river and lake, instances of the ocean
material), nothing standing in water, the manifest's figures, the LODs still nested."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planetbake.assets.placement import surface_point
from planetbake.geometry.icosphere import icosphere
from planetbake.geometry.mesh import normalize
from planetbake.pipeline import bake
from planetbake.preset import Preset
from planetbake.scene import Role
from planetbake.terrain import erosion as er
from planetbake.terrain import water as wa

SPEC = {
    "seed": 7,
    "planet": {"lods": [5, 4, 3]},
    "terrain": {"offset": -0.15, "max_deformation": 0.1},
    "climate": {},
    "rivers": {"min_lake": 1e-4},
    "vegetation": [{"kind": "conifer", "spacing": 0.02, "height": [0.0, 1.0]}],
    "rocks": {"spacing": 0.02, "height": [0.0, 2.0]},
}


def _planet(level: int = 5):  # type: ignore[no-untyped-def]
    sphere = icosphere(level)
    s = er.surface(sphere.vertices, sphere.faces)
    x, y, z = (s.unit[:, k] for k in range(3))
    alt = 1.0 + 0.03 * x + 0.02 * np.cos(6 * y) * np.cos(5 * z)  # slopes, basins, a sea
    return s, alt


def test_lakes_are_flat_inside_their_basins_and_rivers_descend() -> None:
    s, alt = _planet()
    sea = 1.0
    w = wa.rivers(s, alt, sea, 1.0, wa.RiverParams(threshold=3e-4, min_lake=1e-4))
    assert w.lake_count >= 2 and w.heads >= 3 and w.length > 0.1
    v = np.repeat(np.arange(len(alt)), np.diff(s.offsets))
    nb = s.neighbours
    for k in range(w.lake_count):
        inside = w.lake == k
        level = w.level[inside]
        assert (level == level[0]).all()  # exactly flat at its spill level
        assert (w.altitude[inside] < level[0]).all()  # under water
        rim = ~inside[nb] & inside[v]
        assert (np.maximum(w.altitude[nb[rim]], w.level[nb[rim]]) >= level[0]).all()
    river = np.flatnonzero(w.river)
    assert (w.level[w.recv[river]] <= w.level[river]).all()  # never rising along the flow
    end = river.copy()
    for _ in range(len(alt)):
        end = np.where(w.river[end], w.recv[end], end)
    assert ((w.altitude[end] <= sea) | (w.lake[end] >= 0) | (w.level[end] <= sea)).all()
    assert w.rivers is not None and w.rivers.face_count == 2 * len(river)
    assert w.lakes is not None and w.lake_area > 0


def test_carving_cuts_the_beds_and_never_below_the_sea() -> None:
    s, alt = _planet()
    params = wa.RiverParams(threshold=3e-4, min_lake=1e-4)
    flat = wa.rivers(s, alt, 1.0, 1.0, params)
    cut = wa.rivers(s, alt, 1.0, 1.0, wa.RiverParams(threshold=3e-4, min_lake=1e-4, carve=0.002))
    bed = flat.river & cut.river
    assert bed.sum() > 10
    assert (cut.altitude[bed] < flat.altitude[bed]).mean() > 0.9
    assert (
        cut.altitude[~flat.river & ~cut.river & (cut.lake < 0)]
        == flat.altitude[~flat.river & ~cut.river & (cut.lake < 0)]
    ).mean() > 0.95  # elsewhere the ground stays (but for depressions the cut drains)
    assert (cut.altitude[alt > 1.0] > 1.0).all()  # land never cut below the sea


def test_no_lakes_fills_every_depression() -> None:
    s, alt = _planet(4)
    w = wa.rivers(s, alt, 1.0, 1.0, wa.RiverParams(lakes=False))
    assert w.lake_count == 0 and w.lakes is None
    assert (w.altitude >= alt).all()  # filled, never dug


def test_the_preset_section_and_the_memory_guard() -> None:
    from planetbake.resources import estimate_stages

    assert "rivers" not in Preset().canonical()
    p = Preset.model_validate({"rivers": {"threshold": 0.001}})
    assert p.section("rivers").params().threshold == 0.001
    base = Preset.model_validate({"planet": {"lods": [8]}})
    wet = Preset.model_validate({"planet": {"lods": [8]}, "rivers": {}})
    assert estimate_stages(wet)["planet"] - estimate_stages(base)["planet"] == 150 * 20 * 4**8


@pytest.mark.bake
def test_a_bake_with_rivers_and_lakes(tmp_path: Path, validate_gltf) -> None:
    scene = bake(Preset.model_validate(SPEC))
    rivers, lakes = scene.node("rivers"), scene.node("lakes")
    assert (rivers.role, lakes.role) == (Role.RIVER, Role.LAKE)
    assert scene.materials["river"].base == "ocean" and scene.materials["lake"].base == "ocean"
    water = np.concatenate([rivers.mesh.triangles(), lakes.mesh.triangles()])
    planet = scene.node("planet")
    for coarse in planet.chain[1:]:  # filled and carved at the finest level only: nested
        assert (
            coarse.welded[0].tobytes() == planet.mesh.welded[0][: len(coarse.welded[0])].tobytes()
        )
    placed = 0
    for inst in scene.instancers:
        if inst.role != Role.GROUND:
            continue
        dirs = normalize(inst.positions.astype(np.float64))
        _, hit, _ = surface_point(water, dirs)
        assert (hit < 0).all(), inst.name  # nothing stands in a river or a lake
        placed += len(dirs)
    assert placed > 100
    assert scene.water is not None and scene.water.rivers > 0 and scene.water.lakes > 0

    from tests.helpers import run_cli

    preset = tmp_path / "wet.yaml"
    preset.write_text(json.dumps({"name": "wet", **SPEC}))
    out = tmp_path / "out"
    assert run_cli("build", str(preset), "-o", str(out), "-q").exit_code == 0
    folder = out / "wet"
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["rivers"]["count"] == scene.water.rivers
    assert manifest["lakes"]["count"] == scene.water.lakes and manifest["lakes"]["area"] > 0
    for report in validate_gltf([folder / "planet.glb"]):
        assert report["numErrors"] == 0 and report["numWarnings"] == 0, report["messages"]
    result = run_cli("check", str(folder))
    assert result.exit_code == 0, result.output


def test_mouth_distance_sums_each_river_down_to_its_mouth() -> None:
    """Pointer jumping gives each river vertex the plain walk's distance to its mouth."""
    rng = np.random.default_rng(3)
    n = 400
    recv = np.array([max(v - 1 - int(rng.integers(0, 3)), 0) for v in range(n)])  # a forest
    river = (np.arange(n) % 7 != 0) & (recv != np.arange(n))
    step = rng.uniform(0.001, 0.01, n)
    got = wa.mouth_distance(river, recv, step)
    for v in range(n):
        want, u = 0.0, v
        while river[u]:
            want, u = want + step[u], recv[u]
        assert got[v] == pytest.approx(want, rel=1e-12, abs=0)


def test_check_s_lake_components_join_faces_by_shared_corners_in_any_id_order() -> None:
    # check/water.lake_labels: two strips of triangles, their corner ids shuffled as a
    # file may order them, are two lakes (labels equal within a strip, apart across).
    from planetbake.check.water import lake_labels

    rng = np.random.default_rng(5)
    ids = rng.permutation(2 * 5000)
    strips = [ids[:5000], ids[5000:]]
    faces = np.concatenate([np.stack([s[:-2], s[1:-1], s[2:]], axis=1) for s in strips])
    label = lake_labels(faces)
    assert len(np.unique(label[:4998])) == 1 and len(np.unique(label[4998:])) == 1
    assert label[0] != label[-1]
    assert lake_labels(np.zeros((0, 3), np.int64)).size == 0
