"""Output folders: byte-identical bakes, manifest hashes, atomic replacement."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

import planetbake.bake_folder as bake_folder
import planetbake.output as output
from tests.helpers import run_cli, tree

# Bakes through the CLI or in fresh processes, seconds each: the bake stage (pytest -m bake).
pytestmark = pytest.mark.bake


def _bake(out: Path, *extra: str) -> Path:
    result = run_cli("build", "--preset", "earthlike", "--lod", "4", "-o", str(out), "-q", *extra)
    assert result.exit_code == 0, result.output
    return out / "earthlike"


def test_two_bakes_are_byte_identical(tmp_path: Path) -> None:
    # The whole folder, manifest.json included: timings go to --json and stderr only.
    a = tree(_bake(tmp_path / "a"))
    b = tree(_bake(tmp_path / "b"))
    assert a.keys() == b.keys()
    for name in a:
        assert a[name] == b[name], name
    assert "timings" not in json.loads(a["manifest.json"])


def test_different_seed_gives_a_different_planet(tmp_path: Path) -> None:
    a = tree(_bake(tmp_path / "a"))
    b = tree(_bake(tmp_path / "b", "--seed", "8"))
    assert a["planet.glb"] != b["planet.glb"]
    assert json.loads(b["manifest.json"])["seed"] == 8


def test_manifest_lists_every_file_with_its_hash(tmp_path: Path) -> None:
    folder = _bake(tmp_path)
    manifest = json.loads((folder / "manifest.json").read_text())
    listed = {f["path"]: f for f in manifest["files"]}
    on_disk = set(tree(folder)) - {"manifest.json"}
    assert set(listed) == on_disk
    for name, entry in listed.items():
        data = (folder / name).read_bytes()
        assert entry["sha256"] == hashlib.sha256(data).hexdigest()
        assert entry["bytes"] == len(data)
    assert [lod["level"] for lod in manifest["lods"]] == [4, 3, 2, 1]
    for lod in manifest["lods"]:
        assert lod["faces"] == 20 * 4 ** lod["level"]
        assert lod["vertices"] == 3 * lod["faces"]  # flat shaded: 3 corners per face
    assert manifest["seed"] == 7
    assert set(manifest) == {
        "generator",
        "preset",
        "seed",
        "target",
        "instancers",
        "files",
        "lods",
        "meshes",
        "colliders",
        "biomes",  # earthlike has a climate: each biome's LOD0 faces
        "rivers",  # and rivers and lakes
        "lakes",
    }
    assert sum(b["faces"] for b in manifest["biomes"]) == manifest["lods"][0]["faces"]
    assert manifest["rivers"]["count"] > 0 and manifest["lakes"]["count"] > 0
    assert manifest["target"]["name"] == "generic"


def test_no_absolute_paths_or_timestamps_in_assets(tmp_path: Path) -> None:
    folder = _bake(tmp_path)
    for name, data in tree(folder).items():
        if name.endswith(".glb"):
            assert str(tmp_path).encode() not in data
            assert b"2026-" not in data and b"time" not in data.lower()


class _Boom(Exception):
    pass


@pytest.mark.parametrize(("error", "status"), [(_Boom, 1), (KeyboardInterrupt, 130)])
def test_failed_write_keeps_previous_output(tmp_path: Path, monkeypatch, error, status) -> None:
    folder = _bake(tmp_path)
    before = tree(folder)
    real_fsync = output.os.fsync
    calls = {"n": 0}

    def failing_fsync(fd):
        calls["n"] += 1
        if calls["n"] == 3:  # part-way through writing the new files
            raise error()
        real_fsync(fd)

    monkeypatch.setattr(output.os, "fsync", failing_fsync)
    result = run_cli("build", "--preset", "earthlike", "--lod", "3", "-o", str(tmp_path), "-q")
    assert result.exit_code == status
    assert tree(folder) == before  # the previous good output, untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["earthlike"]  # no temp folders left


def test_interrupt_through_cli_exits_130_and_writes_nothing(tmp_path: Path, monkeypatch) -> None:
    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(output.os, "fsync", interrupted)
    result = run_cli("build", "--lod", "2", "-o", str(tmp_path / "o"))
    assert result.exit_code == 130
    assert result.stderr.splitlines()[-1] == "planetbake: interrupted; nothing was written"
    assert list(tmp_path.iterdir()) == []  # the root made for the bake is gone again


def test_rebake_replaces_previous_output(tmp_path: Path) -> None:
    _bake(tmp_path)
    result = run_cli("build", "--preset", "earthlike", "--lod", "2", "-o", str(tmp_path), "-q")
    assert result.exit_code == 0
    manifest = json.loads((tmp_path / "earthlike" / "manifest.json").read_text())
    assert manifest["lods"][0]["level"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["earthlike"]


def test_json_summary(tmp_path: Path) -> None:
    result = run_cli("build", "--lod", "3", "-o", str(tmp_path), "--json")
    assert result.exit_code == 0
    summary = json.loads(result.stdout)
    assert summary["preset"] == "default"
    assert summary["folder"] == str(tmp_path / "default")
    assert {f["path"] for f in summary["files"]} >= {"planet.glb", "planet_LOD0.glb"}
    # The stage timings live here (and in the progress lines), not in the manifest.
    assert set(summary["timings"]) >= {"icosphere", "terrain", "shade", "write"}
    assert all(v >= 0 for v in summary["timings"].values())
    assert result.stderr == ""  # no progress lines mixed into machine output


def test_progress_and_quiet(tmp_path: Path) -> None:
    loud = run_cli("build", "--lod", "3", "-o", str(tmp_path))
    assert "terrain" in loud.stderr and "wrote" in loud.stdout
    quiet = run_cli("build", "--lod", "3", "-o", str(tmp_path), "--quiet")
    assert quiet.stdout == "" and quiet.stderr == ""


def test_gltf_format_writes_json_and_bin(tmp_path: Path) -> None:
    result = run_cli("build", "--lod", "3", "-o", str(tmp_path), "-q", "--format", "gltf")
    assert result.exit_code == 0
    names = {p.name for p in (tmp_path / "default").iterdir()}
    assert {"planet.gltf", "planet.bin", "planet_LOD0.gltf", "planet_LOD0.bin"} <= names
    doc = json.loads((tmp_path / "default" / "planet.gltf").read_text())
    assert doc["buffers"][0]["uri"] == "planet.bin"


def test_a_writer_failing_mid_stream_keeps_previous_output(tmp_path: Path, monkeypatch) -> None:
    # Files are written as they are rendered: a writer that fails after others
    # have reached the temporary folder must still leave the old bake as it was.
    folder = _bake(tmp_path)
    before = tree(folder)
    real = bake_folder.write_parts

    def usd_fails(fmt, scene, stem):
        if fmt == "usdc" and stem.startswith("planet"):
            raise RuntimeError("usd writer broke")
        return real(fmt, scene, stem)

    monkeypatch.setattr(bake_folder, "write_parts", usd_fails)
    result = run_cli("build", "--preset", "earthlike", "--lod", "3", "-o", str(tmp_path), "-q")
    assert result.exit_code == 1
    assert "usd writer broke" in result.stderr
    assert tree(folder) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["earthlike"]


def test_commit_folder_streams_and_records_every_file(tmp_path: Path) -> None:
    files = [("a.bin", b"x" * 10), ("sub/b.bin", b"y" * 3), ("c.bin", b"")]
    seen = {}

    def finish(records):
        seen.update(records)
        return {"last.txt": json.dumps(sorted(records)).encode()}

    records = output.commit_folder(iter(files), tmp_path / "out", finish)
    want = {name: (len(data), hashlib.sha256(data).hexdigest()) for name, data in files}
    assert seen == want
    assert records == {**want, "last.txt": records["last.txt"]}
    assert tree(tmp_path / "out") == {**dict(files), "last.txt": b'["a.bin", "c.bin", "sub/b.bin"]'}
    with pytest.raises(ValueError, match="written twice"):
        output.commit_folder(iter([("a", b"1"), ("a", b"2")]), tmp_path / "dup")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_parts_are_written_and_hashed_as_their_joined_bytes(tmp_path: Path) -> None:
    import numpy as np

    from planetbake.parts import Parts

    arrays = [np.arange(7, dtype=np.float32), np.arange(5, dtype=np.uint16).reshape(5, 1)]
    buffers = [b"head", memoryview(arrays[0]), b"", arrays[1].data, b"\0\0"]
    joined = b"head" + arrays[0].tobytes() + arrays[1].tobytes() + b"\0\0"
    parts = Parts(buffers)
    assert len(parts) == len(joined) and bytes(parts) == joined
    records = output.commit_folder(iter([("p.glb", parts), ("b.bin", joined)]), tmp_path / "out")
    want = (len(joined), hashlib.sha256(joined).hexdigest())
    assert records == {"p.glb": want, "b.bin": want}
    assert tree(tmp_path / "out") == {"p.glb": joined, "b.bin": joined}


def test_the_glb_parts_are_the_glb_writers_bytes() -> None:
    from planetbake.writers import write, write_parts
    from tests.helpers import planet_scene

    scene = planet_scene()
    parts = write_parts("glb", scene, "planet")
    assert {k: bytes(v) for k, v in parts.items()} == write("glb", scene, "planet")
    assert all(not isinstance(v, bytes) for v in parts.values())  # not joined on this path


@pytest.mark.parametrize(
    "error", [KeyboardInterrupt, lambda: OSError(28, "No space left on device")]
)
def test_a_failed_commit_closes_the_writers_at_once(tmp_path: Path, monkeypatch, error) -> None:
    # The glTF files are written on this thread while USD's are made on a writer
    # thread; the commit fails part-way. The stream of files is closed before the
    # error leaves write_outputs: its writer thread is gone, not left for the
    # garbage collector to stop at some later point in whichever thread collects it
    # (once inside threading's own lock, where the next thread start hung for good).
    import gc
    import threading

    from planetbake import bake
    from planetbake.preset import Preset
    from planetbake.preset.loader import with_overrides

    preset = with_overrides(Preset(), lod=2, formats=("glb", "usdc"))
    scene = bake(preset)
    calls = {"n": 0}
    real_fsync = output.os.fsync

    def failing_fsync(fd):
        calls["n"] += 1
        if calls["n"] == 2:
            raise error()
        real_fsync(fd)

    monkeypatch.setattr(output.os, "fsync", failing_fsync)
    gc.disable()
    try:
        with pytest.raises((KeyboardInterrupt, output.ResourceError)):
            bake_folder.write_outputs(scene, preset, tmp_path)
        writers = [
            t for t in threading.enumerate() if t.name.startswith(bake_folder.WRITER_THREADS)
        ]
        assert writers == []
    finally:
        gc.enable()
    assert list(tmp_path.iterdir()) == []  # nothing half-written
