"""planetbake/live without a window: LOD selection by screen coverage, scripts, and
that no command but ``view`` imports the windowing library."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planetbake.errors import InputError
from planetbake.live.lodselect import (
    chain_thresholds,
    default_thresholds,
    distance_for_coverage,
    screen_coverage,
    select_levels,
)
from planetbake.live.overlay import FrameStats, composite, overlay_image
from planetbake.live.script import parse_script
from planetbake.pipeline import screen_coverage as written_thresholds

# Bakes through the CLI or in fresh processes, seconds each: the bake stage (pytest -m bake).
pytestmark = pytest.mark.bake

ROOT = Path(__file__).resolve().parents[1]


def test_coverage_of_a_sphere_matches_its_projected_disc() -> None:
    # fov 90: tan(fov/2) = 1, so a sphere at distance d with sin(t) = r/d projects to a
    # disc of tan(t) half-heights; area over a square viewport of 2 x 2 half-heights.
    d, r = 10.0, 2.0
    tan_t = math.tan(math.asin(r / d))
    cov = screen_coverage(np.array([[0.0, 0.0, 0.0]]), np.array([r]), np.array([0, 0, d]), 90, 1)
    assert cov[0] == pytest.approx(math.pi * tan_t**2 / 4.0, rel=1e-12)
    # Twice as far: about a quarter; a wider window: the same disc over more area.
    far = screen_coverage(np.zeros((1, 3)), np.array([r]), np.array([0, 0, 2 * d]), 90, 1)
    assert far[0] == pytest.approx(cov[0] / 4, rel=0.04)  # not exact: tan(asin(x)) > x
    wide = screen_coverage(np.zeros((1, 3)), np.array([r]), np.array([0, 0, d]), 90, 2)
    assert wide[0] == pytest.approx(cov[0] / 2, rel=1e-12)
    # Inside the sphere the screen is covered; coverage never passes 1.
    inside = screen_coverage(np.zeros((1, 3)), np.array([r]), np.array([0, 0, r / 2]), 30, 1)
    assert inside[0] == 1.0
    near = screen_coverage(np.zeros((1, 3)), np.array([r]), np.array([0, 0, r * 1.01]), 30, 1)
    assert near[0] == 1.0


def test_distance_for_coverage_inverts_screen_coverage() -> None:
    for c in (0.9, 0.5, 0.1, 0.001):
        d = distance_for_coverage(c, 1.3, 30.0, 4 / 3)
        got = screen_coverage(np.zeros((1, 3)), np.array([1.3]), np.array([0, 0, d]), 30, 4 / 3)
        assert got[0] == pytest.approx(c, rel=1e-9)


def test_levels_step_down_at_the_written_thresholds() -> None:
    thresholds = written_thresholds((6, 5, 4, 3))  # what the bake writes: 0.5, 0.25, 0.125, 0
    assert thresholds == (0.5, 0.25, 0.125, 0.0)
    cov = np.array([1.0, 0.5, 0.4999, 0.25, 0.2499, 0.125, 0.1249, 0.01, 0.0])
    assert select_levels(cov, thresholds).tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 3]
    # Zooming out never steps the chain up.
    sweep = np.geomspace(1.0, 1e-4, 200)
    levels = select_levels(sweep, thresholds)
    assert (np.diff(levels) >= 0).all() and set(levels.tolist()) == {0, 1, 2, 3}
    # A single-level chain, or none, is always level 0.
    assert select_levels(cov, (0.0,)).tolist() == [0] * len(cov)
    assert select_levels(cov, ()).tolist() == [0] * len(cov)


def test_thresholds_come_from_the_node_or_the_default_rule() -> None:
    node = {"extras": {"MSFT_screencoverage": [0.6, 0.2, 0]}}
    assert chain_thresholds(node, 3) == ((0.6, 0.2, 0.0), True)
    # The asset files write an empty list today: the rule the planet's chain follows.
    assert chain_thresholds({"extras": {"MSFT_screencoverage": []}}, 3) == ((0.5, 0.25, 0.0), False)
    assert chain_thresholds({}, 1) == ((0.0,), False)
    assert default_thresholds(4) == written_thresholds((6, 5, 4, 3))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("frames 3\nzoom -1\n", "s.txt:2: zoom: the factor must be > 0"),
        ("frames\n", "s.txt:1: frames: takes 1..1 arguments"),
        ("fly 1\n", "s.txt:1: 'fly': not a step"),
        ("camera 0 95\n", "s.txt:1: camera: pitch in -89..89 degrees"),
        ("frames 1\nsize 64 64\n", "s.txt:2: size: only as the first step"),
        ("key z\n", "s.txt:1: key: 'z' is not one of"),
        ("shot a.jpg\n", "s.txt:1: shot: shot FILE.png [overlay]"),
        ("replace 'a b\n", "s.txt:1: No closing quotation"),
        # Numbers must be finite, the camera's within the still's ranges (issue 26).
        ("camera nan 0\n", "s.txt:1: camera: 'nan' is not a finite number"),
        ("camera inf 0\n", "s.txt:1: camera: 'inf' is not a finite number"),
        ("camera 0 0 -inf\n", "s.txt:1: camera: '-inf' is not a finite number"),
        ("camera 0 0 1e10\n", "s.txt:1: camera: distance in (0, 1e+09] scene units"),
        ("camera 400 0\n", "s.txt:1: camera: yaw in -360..360 degrees"),
        ("orbit nan 0\n", "s.txt:1: orbit: 'nan' is not a finite number"),
        ("zoom inf\n", "s.txt:1: zoom: 'inf' is not a finite number"),
        ("pan 0 1e999\n", "s.txt:1: pan: '1e999' is not a finite number"),
        ("wheel NaN\n", "s.txt:1: wheel: 'NaN' is not a finite number"),
        ("drag left inf 0\n", "s.txt:1: drag: 'inf' is not a finite number"),
        ("coverage nan\n", "s.txt:1: coverage: 'nan' is not a finite number"),
    ],
)
def test_bad_script_lines_are_named(text: str, message: str) -> None:
    with pytest.raises(InputError) as err:
        parse_script(text, "s.txt")
    assert str(err.value).startswith(message)


def test_script_steps_parse_with_their_lines() -> None:
    steps = parse_script("size 64 48\n# a comment\n\nzoom 1.5  # out\nshot a.png overlay\n", "s")
    assert [(s.name, s.args, s.line) for s in steps] == [
        ("size", (64, 48), 1),
        ("zoom", (1.5,), 4),
        ("shot", ("a.png", "overlay"), 5),
    ]


def test_overlay_lines_and_composite() -> None:
    stats = FrameStats(2, False, 0.1234, 12345, 678, (0, 600, 78), 16.25)
    assert stats.lines() == [
        "LOD 2 (AUTO)  COVERAGE 0.123",
        "FACES 12,345  INSTANCES 678",
        "ASSETS L1:600 L2:78",
        "FRAME 16.2 MS",
    ]
    img = overlay_image(stats.lines(), ["ERROR: p.yaml:3: seed: bad"], 400)
    assert img.shape[1] <= 400 and img.shape[2] == 4
    reds = (img[..., 0] == 255) & (img[..., 1] == 120)
    assert reds.any() and not reds[: img.shape[0] // 2].any()  # the error is the last line
    base = np.zeros((100, 500, 3), np.uint8)
    out = composite(base, img)
    assert out[: img.shape[0], : img.shape[1]].any() and not out[img.shape[0] :].any()


@pytest.mark.parametrize(
    "args",
    [["--help"], ["presets"], ["schema"], ["preview", "--help"], ["watch", "--help"],
     ["view", "--help"], ["check", "/nonexistent"]],
)  # fmt: skip
def test_no_other_command_imports_the_window_library(args: list[str]) -> None:
    code = (
        "import sys; from planetbake.cli import main\n"
        "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
        "bad = [m for m in ('glfw', 'watchfiles') if m in sys.modules]\n"
        "print('IMPORTED', bad) if bad else None; sys.exit(3 if bad else 0)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_view_without_a_display_says_so_and_exits_2(tmp_path: Path) -> None:
    env = {
        k: v for k, v in __import__("os").environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")
    }
    env["PYTHONPATH"] = str(ROOT)
    preset = tmp_path / "p.yaml"
    preset.write_text("seed: 1\nplanet: {lods: [2]}\n")
    proc = subprocess.run(
        [sys.executable, "-m", "planetbake", "view", str(preset)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no display" in lines[0] and "planetbake watch" in lines[0]
    assert "apt-get install" in lines[0]
    assert not list(tmp_path.glob("*/")), "nothing baked before the window failed"


def _item(name: str, group: str, instances=None):
    from planetbake.gltf.phong import Phong
    from planetbake.gltf.walk import Draw
    from planetbake.live.scene import Item

    pos = np.array([[-1, -1, -1], [1, 1, 1], [1, -1, 1]], np.float32)
    levels = tuple(
        Draw(
            name,
            0,
            "/meshes/0/primitives/0",
            pos,
            None,
            None,
            None,
            Phong("m"),
            np.eye(4),
            instances,
        )
        for _ in range(3)
    )
    item = Item(name, group, levels, (0.5, 0.25, 0.0), True, np.zeros(3), math.sqrt(3))
    return item


def test_choose_switches_instances_one_by_one_and_honours_pins_and_toggles() -> None:
    from dataclasses import replace

    from planetbake.gltf.extensions.gpu_instancing import Instances
    from planetbake.live.scene import LiveScene, choose

    fov, r = 30.0, math.sqrt(3) * 0.1
    # Three copies (scale 0.1) at the distances where they cover 0.6, 0.3 and 0.01.
    dist = [distance_for_coverage(c, r, fov, 1.0) for c in (0.6, 0.3, 0.01)]
    t = np.array([[0, 0, -d] for d in dist], np.float32)
    q = np.tile(np.float32([0, 0, 0, 1]), (3, 1))
    inst = Instances(t, q, np.full((3, 3), 0.1, np.float32), np.zeros(3, np.int32))
    trees = _item("trees", "vegetation", inst)
    trees = replace(trees, spheres=trees.world_spheres())
    planet = _item("planet", "planet")
    scene = LiveScene("s", (planet, trees), np.zeros(3), 2.0)
    eye = np.zeros(3)
    (p, v) = choose(scene, eye, fov, 1.0)
    assert p.parts == ((0, None),) and p.coverage == 1.0  # the eye is inside the planet
    assert [(k, rows.tolist()) for k, rows in v.parts] == [(0, [0]), (1, [1]), (2, [2])]
    assert v.coverage == pytest.approx(0.6, rel=1e-6)
    (pinned,) = choose(scene, eye, fov, 1.0, pinned=7, hidden=frozenset({"planet"}))
    assert [(k, rows.tolist()) for k, rows in pinned.parts] == [(2, [0, 1, 2])]  # clamped


def test_groups_come_from_roles_then_root_names() -> None:
    from planetbake.live.scene import _group

    doc = {"nodes": [
        {"name": "terrain", "extensions": {"MSFT_lod": {"ids": [1]}}}, {"name": "terrain_LOD1"},
        {"name": "rocks", "children": [3]}, {"name": "rocks_rock_0", "extras": {"role": "ground"}},
        {"name": "ringwood", "extras": {"role": "airborne"}},
        {"name": "hull", "extras": {"role": "collider"}},
        {"name": "clouds", "extras": {"role": "airborne"}},
    ]}  # fmt: skip
    assert _group(doc, 0, 0) == "planet"  # an MSFT_lod root without a role
    assert _group(doc, 2, 3) == "rocks"  # ground: the instancer's name tells trees from rocks
    # instancer roles group by the layer's name: two airborne kinds are two groups
    assert _group(doc, 6, 6) == "clouds"
    assert _group(doc, 4, 4) == "ringwood"
    assert _group(doc, 5, 5) == "colliders"  # a role drawn as its own group, whatever the name


def test_saves_reports_the_preset_and_its_textures_not_other_files(tmp_path: Path) -> None:
    import os
    import queue
    import threading
    import time

    from planetbake.live.rebake import saves

    preset, texture, other = tmp_path / "p.yaml", tmp_path / "t.png", tmp_path / "notes.txt"
    for f in (preset, texture, other):
        f.write_bytes(b"0")
    stop, seen = threading.Event(), queue.Queue()

    def watch() -> None:
        for hit in saves(preset, lambda: (texture.resolve(),), stop):
            seen.put(hit)

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        time.sleep(1.0)  # the watcher's inotify set-up
        other.write_bytes(b"1")
        texture.write_bytes(b"1")
        assert seen.get(timeout=20) == {texture.resolve()}
        tmp = tmp_path / ".p.yaml.tmp"
        tmp.write_bytes(b"1")
        os.replace(tmp, preset)  # an editor's save: a new file renamed over the old one
        assert seen.get(timeout=20) == {preset.resolve()}
        other.write_bytes(b"2")
        with pytest.raises(queue.Empty):
            seen.get(timeout=1.5)
    finally:
        stop.set()
        thread.join(timeout=10)
    assert not thread.is_alive()


def test_a_save_before_the_watch_is_up_is_not_lost(tmp_path: Path) -> None:
    import threading

    from planetbake.live.rebake import saves, stamp

    preset = tmp_path / "p.yaml"
    preset.write_text("seed: 1\n")
    baked = stamp([preset])
    preset.write_text("seed: 22\n")  # saved while the first bake ran
    stop = threading.Event()
    gen = saves(preset, tuple, stop, lambda: stamp([preset]) != baked)
    try:
        assert next(gen) == {preset.resolve()}
    finally:
        stop.set()
        gen.close()


@pytest.mark.parametrize(
    "coverage",
    [[0.6, float("nan"), 0.0], [0.0, 0.2, 0.6], [2.0, 1.0, 0.0], ["a", "b", "c"], [0.6, 0.2]],
    ids=["nan", "increasing", "over-one", "strings", "too-few"],
)
def test_the_viewer_ignores_coverages_check_refuses(coverage) -> None:
    # One rule for both (gltf.extensions.msft_lod.coverage_problems): what check
    # reports as tampered, the viewer replaces by the planet's own rule.
    assert chain_thresholds({"extras": {"MSFT_screencoverage": coverage}}, 3) == (
        default_thresholds(3),
        False,
    )


def test_rivers_and_lakes_are_drawn_and_toggle_with_the_ocean(tmp_path: Path) -> None:
    """A bake with rivers and lakes (a test preset): the viewer loads both as items of the
    ocean's group, draws them, and O hides them with the ocean."""
    import json

    from planetbake.live.scene import choose, load_live_scene
    from tests.helpers import run_cli
    from tests.test_rivers import SPEC

    preset = tmp_path / "wet.yaml"
    preset.write_text(json.dumps({"name": "wet", **SPEC}))
    result = run_cli("build", str(preset), "--format", "glb", "-o", str(tmp_path), "-q")
    assert result.exit_code == 0, result.output
    scene = load_live_scene(tmp_path / "wet" / "planet.glb")
    water = {i for i, it in enumerate(scene.items) if it.name in ("ocean", "rivers", "lakes")}
    assert {scene.items[i].name for i in water} == {"ocean", "rivers", "lakes"}
    assert {scene.items[i].group for i in water} == {"ocean"}
    rivers = next(it for it in scene.items if it.name == "rivers")
    assert rivers.levels[0].face_count > 50 and len(rivers.levels) == 1
    eye = scene.centre + np.array([0.0, 0.0, 4.0 * scene.radius])

    def drawn(hidden: frozenset[str]) -> set[str]:
        chosen = choose(scene, eye, 40.0, 1.0, hidden=hidden)
        return {scene.items[c.item].name for c in chosen}

    assert {"ocean", "rivers", "lakes"} <= drawn(frozenset())
    assert not {"ocean", "rivers", "lakes"} & drawn(frozenset({"ocean"}))
