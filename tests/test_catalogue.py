"""Catalogues: expansion and validation, content keys, resume, failures, memory caps."""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from planetbake.catalogue import code_hash, expand, job_key, run_catalogue
from planetbake.catalogue.jobs import complete_files
from planetbake.cli import main
from planetbake.errors import PresetError
from planetbake.resources import estimate_peak_bytes

# Bakes through the CLI or in fresh processes, seconds each: the bake stage (pytest -m bake).
pytestmark = pytest.mark.bake

# A planet without assets: a catalogue job bakes in about a second.
TINY = """\
name: tiny
planet: {lods: [3, 2]}
vegetation: []
rocks: {count: 0}
clouds: {enabled: false}
ring: {enabled: false}
output: {formats: [glb], lod_files: false}
"""


def write_catalogue(folder: Path, body: str) -> Path:
    (folder / "tiny.yaml").write_text(TINY)
    path = folder / "cat.yaml"
    path.write_text(textwrap.dedent(body))
    return path


def tree_hashes(folder: Path) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def bake_hashes(root: Path, summary: dict) -> dict[str, dict]:
    """sha256 of every bake file by job key, and the manifest (which holds no
    timings: it is the same bytes on every run)."""
    out = {}
    for r in summary["results"]:
        folder = root / r["folder"] / r["name"]
        files = {k: v for k, v in tree_hashes(folder).items() if k != "manifest.json"}
        manifest = json.loads((folder / "manifest.json").read_text())
        assert "timings" not in manifest
        out[r["key"]] = {"files": files, "manifest": manifest}
    return out


# --- expansion and validation ------------------------------------------------------------


def test_product_order_and_rows(tmp_path):
    path = write_catalogue(
        tmp_path,
        """\
        presets: [tiny.yaml, default]
        seeds: {start: 5, count: 2}
        sweep:
          terrain.max_deformation: [0.05, 0.1]
        lod: 2
        rows:
          - {preset: tiny.yaml, seed: 9, set: {terrain.sea_level: 0.2}}
        """,
    )
    _, jobs = expand(path)
    assert len(jobs) == 2 * 2 * 2 + 1
    head = [(j.label, j.sweep[0][1], j.seed) for j in jobs[:4]]
    assert head == [
        ("tiny.yaml", 0.05, 5),
        ("tiny.yaml", 0.05, 6),
        ("tiny.yaml", 0.1, 5),
        ("tiny.yaml", 0.1, 6),
    ]
    for j in jobs:
        assert j.preset["planet"]["lods"][0] == 2  # lod applies to every job
        assert j.folder.endswith(j.key[:12]) and j.folder.startswith(j.name)
    assert jobs[0].preset["terrain"]["max_deformation"] == 0.05
    last = jobs[-1]
    assert (last.seed, last.preset["terrain"]["sea_level"]) == (9, 0.2)
    assert len({j.key for j in jobs}) == len(jobs)


@pytest.mark.parametrize(
    "body, line, key, words",
    [
        ("presets: [tiny.yaml]\nseeds: [1]\nsweeep: {}\n", 3, "sweeep", "did you mean 'sweep'"),
        ("presets: [tiny.yaml]\nsweep:\n  terrain.max_deformation: [0.1, 7]\n", 3,
         "sweep.terrain.max_deformation[1]", "less than or equal to 0.9 (got 7)"),
        ("presets: [tiny.yaml]\nsweep:\n  terrain.max_deformaton: [0.1]\n", 3,
         "sweep.terrain.max_deformaton", "did you mean 'max_deformation'"),
        ("presets:\n  - tiny.yaml\n  - earthlik\n", 3, "presets[1]", "did you mean 'earthlike'"),
        ("presets: [missing.yaml]\n", 1, "presets[0]", "not found"),
        ("rows:\n  - {preset: tiny.yaml, seed: 2}\n  - {preset: tiny.yaml, seed: 2}\n", 3,
         "rows[1]", "same job as rows[0]"),
        ("seeds: [1]\n", 1, "", "needs 'presets' or 'rows'"),
        ("presets: [tiny.yaml]\nlod: 99\n", 2, "lod", "less than or equal to 14"),
        ("presets: [tiny.yaml\n", 2, "", "YAML syntax error"),
        ("presets: [tiny.yaml]\nrows:\n  - {preset: tiny.yaml, sed: 1}\n", 3, "rows[0].sed",
         "did you mean 'seed'"),
    ],
)  # fmt: skip
def test_bad_catalogue_names_line_and_key(tmp_path, body, line, key, words):
    path = write_catalogue(tmp_path, body)
    with pytest.raises(PresetError) as err:
        expand(path)
    assert (err.value.file, err.value.line) == (str(path), line), str(err.value)
    assert err.value.key == key
    assert words in str(err.value)


def test_bad_catalogue_exits_2_and_starts_nothing(tmp_path):
    path = write_catalogue(
        tmp_path,
        """\
        presets: [tiny.yaml]
        seeds: [1, 2]
        sweep:
          terrain.max_deformation: [0.1, -3]
        """,
    )
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["catalogue", str(path), "-o", str(out)])
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"planetbake: error: {path}:4: ")
    assert not out.exists()  # every job is validated before the first one runs


# --- keys ----------------------------------------------------------------------------------


def test_keys_stable_across_processes(tmp_path):
    path = write_catalogue(tmp_path, "presets: [tiny.yaml, ice]\nseeds: [1, 2]\nlod: 2\n")
    here = [j.key for j in expand(path)[1]]
    script = (
        f"from planetbake.catalogue import expand; print([j.key for j in expand({str(path)!r})[1]])"
    )
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    there = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        check=True,
        env=env,
        cwd=tmp_path,
    ).stdout
    assert there.strip() == str(here)


def test_keys_change_with_every_input(tmp_path, monkeypatch):
    path = write_catalogue(tmp_path, "presets: [tiny.yaml]\nseeds: [1]\nlod: 2\n")
    (job,) = expand(path)[1]
    base = job.to_preset()
    from planetbake.preset.loader import with_overrides

    variants = {
        "seed": with_overrides(base, seed=2),
        "lod": with_overrides(base, lod=3),
        "formats": with_overrides(base, formats=("glb", "usda")),
        "preset key": type(base).model_validate(
            {**base.canonical(), "terrain": {**base.canonical()["terrain"], "offset": 0.01}}),
    }  # fmt: skip
    keys = {name: job_key(p) for name, p in variants.items()}
    keys["code"] = job_key(base, code="0" * 64)
    expand_module = importlib.import_module("planetbake.catalogue.expand")
    with monkeypatch.context() as m:
        m.setattr(expand_module, "__version__", "99.0.0")
        keys["version"] = job_key(base)
    assert job.key == job_key(base)
    assert len(set(keys.values()) | {job.key}) == len(keys) + 1, keys


def test_code_hash_sees_any_source_change(tmp_path):
    src = Path(__file__).resolve().parent.parent / "planetbake"
    copy = tmp_path / "pkg"
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = code_hash.__wrapped__(str(copy))
    assert before == code_hash.__wrapped__(str(copy))
    with open(copy / "noise" / "perlin.py", "a") as f:
        f.write("\n# a change\n")
    assert code_hash.__wrapped__(str(copy)) != before


def test_texture_bytes_are_in_the_key(tmp_path):
    import numpy as np

    from planetbake.images import encode_png

    tex = tmp_path / "t.png"
    tex.write_bytes(encode_png(np.zeros((4, 4, 3), np.uint8)))
    (tmp_path / "tex.yaml").write_text(
        TINY.replace("name: tiny", "name: tex") + "materials: {terrain: {texture: t.png}}\n"
    )
    path = write_catalogue(tmp_path, "presets: [tex.yaml]\nlod: 2\n")
    first = expand(path)[1][0].key
    tex.write_bytes(encode_png(np.full((4, 4, 3), 200, np.uint8)))
    assert expand(path)[1][0].key != first
    # The job bakes with its texture, found beside its preset file.
    summary = run_catalogue(path, tmp_path / "out", executor="serial", pictures=False)
    assert summary["results"][0]["status"] == "ok", summary["results"][0]["message"]


# --- running, resuming, failures -----------------------------------------------------------


def test_resume_skips_complete_jobs_and_rebakes_broken_ones(tmp_path):
    path = write_catalogue(tmp_path, "presets: [tiny.yaml]\nseeds: [1, 2, 3]\nlod: 2\n")
    out = tmp_path / "out"
    first = run_catalogue(path, out, executor="serial", pictures=False)
    assert [r["status"] for r in first["results"]] == ["ok"] * 3 and first["exit_status"] == 0
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*/tiny/planet.glb")}  # not colliders/
    hashes = bake_hashes(out, first)
    # A bake whose bytes no longer match its manifest is not complete.
    broken = out / first["results"][1]["folder"] / "tiny" / "planet.glb"
    broken.write_bytes(broken.read_bytes()[:-4])
    second = run_catalogue(path, out, executor="serial", pictures=False)
    assert [r["status"] for r in second["results"]] == ["skipped", "ok", "skipped"]
    for p, stamp in stamps.items():
        assert (p.stat().st_mtime_ns == stamp) == (p != broken)
    assert bake_hashes(out, second) == hashes  # the re-bake made the same bytes
    record = json.loads((out / "catalogue.json").read_text())
    assert "planet.glb" in [f["path"] for f in record["results"][1]["files"]]
    assert record["results"][1]["bytes"] > 0 and record["results"][0]["status"] == "skipped"


def test_resume_after_kill_mid_run(tmp_path):
    path = write_catalogue(tmp_path, "presets: [tiny.yaml]\nseeds: [1, 2, 3, 4, 5, 6]\nlod: 2\n")
    out = tmp_path / "out"
    _, jobs = expand(path)
    cmd = [
        sys.executable,
        "-m",
        "planetbake",
        "catalogue",
        str(path),
        "-o",
        str(out),
        "-q",
        "-j",
        "1",
    ]
    proc = subprocess.Popen(cmd, start_new_session=True, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 240  # a guard against a hang, not a speed assertion
        while time.monotonic() < deadline and proc.poll() is None:
            if sum(complete_files(out, j) is not None for j in jobs) >= 2:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI, its forkserver and pool workers
        proc.wait()
    done = [j for j in jobs if complete_files(out, j) is not None]
    assert 2 <= len(done) < len(jobs), "the kill should land in the middle of the run"
    stamps = {j.key: (out / j.folder / "tiny" / "manifest.json").stat().st_mtime_ns for j in done}
    res = CliRunner().invoke(main, ["catalogue", str(path), "-o", str(out), "--json", "-j", "1"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    status = {r["key"]: r["status"] for r in summary["results"]}
    assert {k for k, s in status.items() if s == "skipped"} == set(stamps)
    assert all(s in ("ok", "skipped") for s in status.values())
    for key, stamp in stamps.items():
        job = next(j for j in jobs if j.key == key)
        assert (out / job.folder / "tiny" / "manifest.json").stat().st_mtime_ns == stamp
    assert all(complete_files(out, j) is not None for j in jobs)
    assert not list(out.rglob(".tiny.tmp-*"))  # the interrupted write left nothing behind


def test_failing_job_is_isolated_and_reported(tmp_path):
    path = write_catalogue(
        tmp_path,
        """\
        rows:
          - {preset: tiny.yaml, seed: 1, set: {planet.lods: [2]}}
          - {preset: tiny.yaml, seed: 2, set: {planet.lods: [14]}}
          - {preset: tiny.yaml, seed: 3, set: {planet.lods: [2]}}
        """,
    )
    out, junit = tmp_path / "out", tmp_path / "junit.xml"
    res = CliRunner().invoke(
        main, ["catalogue", str(path), "-o", str(out), "--json", "-j", "1", "--junit", str(junit)]
    )
    assert res.exit_code == 1, res.output
    summary = json.loads(res.stdout)
    assert [r["status"] for r in summary["results"]] == ["ok", "failed", "ok"]
    assert "memory" in summary["results"][1]["message"]
    assert json.loads((out / "catalogue.json").read_text())["failed"] == 1
    xml = junit.read_text()
    assert xml.count("<testcase") == 3 and xml.count("<failure") == 1 and "memory" in xml


def test_pool_concurrency_capped_by_memory(tmp_path):
    path = write_catalogue(tmp_path, "presets: [tiny.yaml]\nseeds: [1, 2, 3, 4]\nlod: 2\n")
    _, jobs = expand(path)
    need = estimate_peak_bytes(jobs[0].to_preset())
    two = run_catalogue(
        path,
        tmp_path / "a",
        executor="local",
        workers=4,
        memory_limit=int(2.5 * need),
        pictures=False,
    )
    assert two["exit_status"] == 0 and two["peak_running"] == 2
    one = run_catalogue(
        path,
        tmp_path / "b",
        executor="local",
        workers=4,
        memory_limit=int(1.5 * need),
        pictures=False,
    )
    assert one["exit_status"] == 0 and one["peak_running"] == 1
    none = run_catalogue(
        path, tmp_path / "c", executor="local", workers=4, memory_limit=need // 2, pictures=False
    )
    assert none["failed"] == 4 and none["peak_running"] == 0
    assert all("limit is" in r["message"] for r in none["results"])
    serial = run_catalogue(path, tmp_path / "d", executor="serial", pictures=False)
    assert bake_hashes(tmp_path / "a", two) == bake_hashes(tmp_path / "d", serial)


def test_emitted_commands_make_the_same_bytes(tmp_path):
    path = write_catalogue(
        tmp_path,
        """\
        presets: [tiny.yaml]
        seeds: [4]
        sweep: {terrain.max_deformation: [0.07]}
        lod: 2
        """,
    )
    res = CliRunner().invoke(
        main, ["catalogue", str(path), "-o", str(tmp_path / "farm"), "--emit-commands"]
    )
    assert res.exit_code == 0, res.output
    (line,) = res.stdout.strip().splitlines()
    assert line.startswith("planetbake build ")
    args = line.split()[2:]
    built = CliRunner().invoke(main, ["build", *args])
    assert built.exit_code == 0, built.output
    farm = run_catalogue(path, tmp_path / "farm", executor="serial", pictures=False)
    assert farm["results"][0]["status"] == "skipped"  # the farm's bake counts as complete
    here = run_catalogue(path, tmp_path / "here", executor="serial", pictures=False)
    assert bake_hashes(tmp_path / "farm", farm) == bake_hashes(tmp_path / "here", here)


def test_a_farm_job_folder_holds_its_inputs_and_bakes_the_pools_bytes(tmp_path):
    """A job whose preset reads a texture and a height map (below its folder) gets a copy
    of each in its job folder; its build line bakes there with no absolute path in any
    file, byte for byte the pool's bake (the paths recorded as the preset wrote them)."""
    import shutil

    examples = Path(__file__).resolve().parent.parent / "examples"
    (tmp_path / "img").mkdir()
    shutil.copy(examples / "moss.png", tmp_path / "img" / "moss.png")
    shutil.copy(examples / "height.png", tmp_path / "height.png")
    (tmp_path / "tex.yaml").write_text(
        TINY.replace("name: tiny", "name: tex")
        + "materials: {terrain: {texture: img/moss.png}}\n"
        + "terrain: {layers: [{kind: ridged, weight: 0.8}, {kind: map, path: height.png, weight: 0.2}]}\n"
    )
    path = write_catalogue(tmp_path, "presets: [tex.yaml]\nlod: 2\n")
    farm = tmp_path / "farm"
    res = CliRunner().invoke(main, ["catalogue", str(path), "-o", str(farm), "--emit-commands"])
    assert res.exit_code == 0, res.output
    (line,) = res.stdout.strip().splitlines()
    assert "--allow-external-textures" not in line  # its inputs are its own
    (job,) = [p for p in farm.iterdir() if p.is_dir()]
    assert (job / "img" / "moss.png").read_bytes() == (tmp_path / "img" / "moss.png").read_bytes()
    assert (job / "height.png").read_bytes() == (tmp_path / "height.png").read_bytes()
    assert str(tmp_path) not in (job / "preset.yaml").read_text()
    moved = tmp_path / "elsewhere"  # the job folder bakes alone, wherever it is
    shutil.move(str(job), moved)
    built = CliRunner().invoke(main, ["build", str(moved / "preset.yaml"), "-o", str(moved), "-q"])
    assert built.exit_code == 0, built.output
    for f in (moved / "tex").rglob("*"):
        if f.is_file():
            assert str(tmp_path).encode() not in f.read_bytes(), f
    shutil.move(str(moved), job)
    farm_run = run_catalogue(path, farm, executor="serial", pictures=False)
    assert farm_run["results"][0]["status"] == "skipped"  # the farm's bake counts as complete
    here = run_catalogue(path, tmp_path / "here", executor="serial", pictures=False)
    assert bake_hashes(farm, farm_run) == bake_hashes(tmp_path / "here", here)


def test_example_catalogue_expands():
    example = Path(__file__).resolve().parent.parent / "examples" / "catalogue.yaml"
    cat, jobs = expand(example)
    assert len(jobs) == 3 * 4 * 2 + 2  # presets x seeds x sweep values, and two rows
    assert {j.label for j in jobs} == {"earthlike", "desert", "custom.yaml", "ice", "volcanic"}
    assert all(j.formats == ("glb", "usdc") for j in jobs)


# --- what counts as a verified bake (issue 26) --------------------------------------------


def _manifest_edit(bake: Path, change) -> None:
    path = bake / "manifest.json"
    manifest = json.loads(path.read_text())
    change(manifest)
    path.write_text(json.dumps(manifest, indent=2) + "\n")


def _listed(manifest: dict, rel: str, data: bytes) -> None:
    sha = hashlib.sha256(data).hexdigest()
    manifest["files"].append({"path": rel, "bytes": len(data), "sha256": sha})


DAMAGES = {
    # Each leaves a bake that is not the job's, or not all there: baked again.
    "same-size-other-bytes": lambda b, j: (b / "planet.glb").write_bytes(
        (b / "planet.glb").read_bytes()[:-1] + b"\x01"
    ),
    "a-listed-file-missing": lambda b, j: next(b.glob("colliders/*.glb")).unlink(),
    "climbing-path": lambda b, j: _manifest_edit(
        b, lambda m: _listed(m, "../job.json", (b.parent / "job.json").read_bytes())
    ),
    "absolute-path": lambda b, j: _manifest_edit(
        b, lambda m: _listed(m, str(b.parent / "job.json"), (b.parent / "job.json").read_bytes())
    ),
    "other-seed": lambda b, j: _manifest_edit(b, lambda m: m.update(seed=m["seed"] + 1)),
    "other-preset": lambda b, j: _manifest_edit(b, lambda m: m.update(preset="other")),
    "not-planetbakes": lambda b, j: _manifest_edit(b, lambda m: m.update(generator="gltfpack")),
    "main-file-unlisted": lambda b, j: _manifest_edit(
        b, lambda m: m.update(files=[f for f in m["files"] if f["path"] != "planet.glb"])
    ),
    "other-key": lambda b, j: (b.parent / "job.json").write_text(
        (b.parent / "job.json").read_text().replace(j.key, "0" * 64)
    ),
}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_a_bake_is_complete_only_when_it_is_the_jobs_and_all_there(tmp_path, damage):
    path = write_catalogue(tmp_path, "presets: [tiny.yaml]\nseeds: [1]\nlod: 2\n")
    out = tmp_path / "out"
    run_catalogue(path, out, executor="serial", pictures=False)
    (job,) = expand(path)[1]
    bake = out / job.folder / job.name
    assert complete_files(out, job) is not None
    DAMAGES[damage](bake, job)
    assert complete_files(out, job) is None


def test_a_file_the_manifest_does_not_list_leaves_a_bake_complete(tmp_path):
    # README: complete is "every file present with its size and sha256"; a note beside
    # them does not make the bake another one.
    path = write_catalogue(tmp_path, "presets: [tiny.yaml]\nseeds: [1]\nlod: 2\n")
    out = tmp_path / "out"
    run_catalogue(path, out, executor="serial", pictures=False)
    (job,) = expand(path)[1]
    (out / job.folder / job.name / "NOTES.txt").write_text("mine")
    assert complete_files(out, job) is not None
