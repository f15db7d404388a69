"""Hostile glTF files: tampered copies of a real bake against the Khronos validator,
a seeded mutation corpus (byte flips, truncation, JSON fields of the wrong type or
size), worst cases under a memory limit, and bake folders holding symlinks, FIFOs
and URIs that lead elsewhere.

Promises held: ``check`` reports findings (never an internal error) and flags every
file the validator finds an error in; the preview's reader refuses with one line
(InputError, exit 2); nothing allocates past the reader's budget; nothing outside
the bake folder is read; a FIFO does not hang anything.
"""

from __future__ import annotations

import copy
import json
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planetbake.bake_folder import write_outputs
from planetbake.check import check_folder
from planetbake.check.gltf import Facts, check_gltf
from planetbake.check.targets import target_runs
from planetbake.errors import InputError
from planetbake.gltf.graph import lod_count
from planetbake.gltf.validate import READ_BUDGET
from planetbake.pipeline import bake
from planetbake.preset import builtin_path, load_preset
from planetbake.preset.loader import with_overrides
from planetbake.preview import PreviewOptions, load_scene
from planetbake.preview import _draws as preview_draws
from planetbake.preview import _views as preview_views
from tests.helpers import ROOT
from tests.test_check import rehash, write_glb
from tests.test_gltf import read_glb

# Bakes through the CLI or in fresh processes, seconds each: the bake stage (pytest -m bake).
pytestmark = pytest.mark.bake

SEED = 20261215


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    """A small real bake (earthlike at level 2, glb only): the planet with its LOD
    chain and ocean, and the rocks instancer (EXT_mesh_gpu_instancing)."""
    preset = with_overrides(load_preset(builtin_path("earthlike")), lod=2, formats=("glb",))
    scene = bake(preset)
    rocks = min(scene.instancers, key=lambda i: len(i.prototypes))
    small = scene.subset(scene.nodes, scene.name, (rocks,))
    return write_outputs(small, preset, tmp_path_factory.mktemp("fuzzbase")).folder


@pytest.fixture(scope="module")
def glb(base: Path) -> tuple[dict, bytes]:
    return read_glb((base / "planet.glb").read_bytes())


def check_file(folder: Path, data: bytes, name: str = "planet.glb") -> list[str]:
    """The findings of ``check`` on ``data`` written as ``folder/name``; asserts that
    every problem was a finding and none an internal error."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_bytes(data)
    runs, _ = check_gltf(folder, name, Facts())
    lines = [f.line() for r in runs for f in r.findings]
    internal = [x for x in lines if "could not be checked" in x]
    assert not internal, internal
    assert all(len(x) < 2000 for x in lines), max(lines, key=len)[:300]
    return lines


def preview_read(path: Path) -> str | None:
    """What the preview does before it needs GL (load, every LOD's draws, the camera);
    None when it would render, else its one-line error."""
    try:
        gf = load_scene(path)
        for lod in range(lod_count(gf.doc)):
            preview_views(preview_draws(gf, lod), PreviewOptions(), [30.0])
    except InputError as exc:
        message = str(exc)
        assert "\n" not in message and len(message) < 600, message[:300]
        return message
    return None


# --- tampered files against the Khronos validator ---------------------------------


def _attr(doc: dict, node: str, semantic: str) -> int:
    n = next(n for n in doc["nodes"] if n.get("name") == node)
    return doc["meshes"][n["mesh"]]["primitives"][0]["attributes"][semantic]


def _view_of(doc: dict, accessor: int) -> dict:
    return doc["bufferViews"][doc["accessors"][accessor]["bufferView"]]


def _floats(doc: dict, binary: bytearray, accessor: int) -> np.ndarray:
    """A writable float32 view of an accessor's data inside ``binary``."""
    view, acc = _view_of(doc, accessor), doc["accessors"][accessor]
    width = {"VEC2": 2, "VEC3": 3, "VEC4": 4}[acc["type"]]
    start = view["byteOffset"] + acc.get("byteOffset", 0)
    return np.frombuffer(binary, np.float32, acc["count"] * width, start).reshape(-1, width)


def _instancing(doc: dict) -> dict:
    node = next(n for n in doc["nodes"] if "EXT_mesh_gpu_instancing" in n.get("extensions", {}))
    return node["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]


def t_min(doc, b):
    doc["accessors"][_attr(doc, "planet", "POSITION")]["min"][0] -= 0.5


def t_max(doc, b):
    doc["accessors"][_attr(doc, "ocean", "POSITION")]["max"][2] += 0.25


def t_index(doc, b):
    n = next(n for n in doc["nodes"] if n["name"] == "ocean")  # the planet is a soup
    acc = doc["accessors"][doc["meshes"][n["mesh"]]["primitives"][0]["indices"]]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = {5123: np.uint16, 5125: np.uint32}[acc["componentType"]]
    np.frombuffer(b, dtype, 1, view["byteOffset"])[0] = 60000


def t_quaternion(doc, b):
    next(n for n in doc["nodes"] if n["name"] == "ocean")["rotation"] = [0.0, 0.0, 0.8, 0.8]


def t_instance_quaternion(doc, b):
    _floats(doc, b, _instancing(doc)["ROTATION"])[0] *= 1.5


def t_misaligned(doc, b):
    _view_of(doc, _attr(doc, "planet", "NORMAL"))["byteOffset"] += 2


def t_undeclared(doc, b):
    doc["extensionsUsed"].remove("MSFT_lod")


def t_truncated(doc, b):
    del b[len(b) // 2 :]


def t_nan(doc, b):
    _floats(doc, b, _attr(doc, "planet", "POSITION"))[5, 1] = np.nan


def t_normal(doc, b):
    _floats(doc, b, _attr(doc, "ocean", "NORMAL"))[3] *= 3.0


def t_view_past_buffer(doc, b):
    doc["bufferViews"][-1]["byteLength"] += 4096


def t_count(doc, b):
    doc["accessors"][_attr(doc, "planet", "NORMAL")]["count"] += 7


def t_stride(doc, b):
    doc["bufferViews"][0]["byteStride"] = 2


def t_reference(doc, b):
    prim = doc["meshes"][0]["primitives"][0]
    prim["attributes"]["COLOR_0"] = len(doc["accessors"]) + 3


def t_cycle(doc, b):
    doc["nodes"][1]["children"] = [0]


def t_component(doc, b):
    doc["accessors"][0]["componentType"] = 5127


def t_instance_count(doc, b):
    doc["accessors"][_instancing(doc)["SCALE"]]["count"] -= 1


def t_sparse(doc, b):
    # Indices read from float colour bytes: garbage, far outside the accessor.
    colors = _attr(doc, "planet", "COLOR_0")
    doc["accessors"][_attr(doc, "ocean", "POSITION")]["sparse"] = {
        "count": 4,
        "indices": {"bufferView": doc["accessors"][colors]["bufferView"], "componentType": 5125},
        "values": {"bufferView": doc["accessors"][_attr(doc, "ocean", "POSITION")]["bufferView"]},
    }


TAMPERS = {
    f.__name__[2:]: f
    for f in (
        t_min,
        t_max,
        t_index,
        t_quaternion,
        t_instance_quaternion,
        t_misaligned,
        t_undeclared,
        t_truncated,
        t_nan,
        t_normal,
        t_view_past_buffer,
        t_count,
        t_stride,
        t_reference,
        t_cycle,
        t_component,
        t_instance_count,
        t_sparse,
    )
}


def tampered_glb(doc: dict, binary: bytes, fn) -> bytes:
    doc, b = copy.deepcopy(doc), bytearray(binary)
    fn(doc, b)
    if fn is t_truncated:  # keep the declared length: the bytes are missing
        declared = doc.get("buffers", [{}])[0].get("byteLength", len(binary))
        data = write_glb(doc, bytes(b))
        head = json.loads(data[20 : 20 + int.from_bytes(data[12:16], "little")])
        head["buffers"][0]["byteLength"] = declared
        return write_glb(head, bytes(b), length=False)
    return write_glb(doc, bytes(b))


def test_check_flags_every_file_the_validator_rejects(glb, base, tmp_path, validate_gltf) -> None:
    doc, binary = glb
    files = {"control": write_glb(doc, binary)}
    files.update({name: tampered_glb(doc, binary, fn) for name, fn in TAMPERS.items()})
    paths = []
    for name, data in files.items():
        (tmp_path / f"{name}.glb").write_bytes(data)
        paths.append(tmp_path / f"{name}.glb")
    reports = dict(zip(files, validate_gltf(paths), strict=True))
    assert reports["control"]["numErrors"] == 0, reports["control"]["messages"]
    assert check_file(tmp_path / "control", files["control"]) == []
    rejected = [n for n, r in reports.items() if r["numErrors"]]
    assert len(rejected) >= 12, {n: r["numErrors"] for n, r in reports.items()}
    missed = {}
    for name in files:
        found = check_file(tmp_path / name, files[name])
        if reports[name]["numErrors"] and not found:
            missed[name] = [m["code"] for m in reports[name]["messages"] if m["severity"] == 0]
        # The preview's reader refuses or reads every one of them without a crash.
        preview_read(tmp_path / name / "planet.glb")
    assert not missed, missed


# --- a seeded mutation corpus -------------------------------------------------------

WEIRD = [
    None,
    True,
    -1,
    0,
    2**31,
    2**64,
    10**300,
    -(2**53),
    1e308,
    -1e-300,
    0.5,
    "x",
    "",
    [],
    {},
    [1, 2],
    [[[]]],
    {"a": 1},
    "../../etc/passwd",
    "data:,x",
    5127,
    list(range(40)),
]


def _paths(value, path=()):
    """Every (container path, key) in a JSON value, iteratively."""
    out, stack = [], [(value, path)]
    while stack:
        v, p = stack.pop()
        items = v.items() if isinstance(v, dict) else enumerate(v) if isinstance(v, list) else ()
        for k, child in items:
            out.append((*p, k))
            if isinstance(child, dict | list) and len(p) < 12:
                stack.append((child, (*p, k)))
    return out


def _mutate_json(doc: dict, rng: random.Random) -> dict:
    doc = copy.deepcopy(doc)
    paths = [p for p in _paths(doc) if p[0] not in ("asset",) or rng.random() < 0.05]
    for _ in range(rng.choice((1, 1, 2, 3))):
        path = rng.choice(paths)
        parent = doc
        try:
            for key in path[:-1]:
                parent = parent[key]
            if rng.random() < 0.15 and isinstance(parent, dict):
                parent.pop(path[-1], None)
            else:
                parent[path[-1]] = copy.deepcopy(rng.choice(WEIRD))
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation changed the way there
    return doc


def corpus(doc: dict, binary: bytes, data: bytes) -> list[tuple[str, bytes]]:
    rng = random.Random(SEED)
    out = []
    for i in range(40):  # byte flips anywhere, the JSON chunk most of all
        b = bytearray(data)
        for _ in range(rng.randint(1, 6)):
            where = rng.randrange(len(b)) if rng.random() < 0.5 else rng.randrange(12, 20 + 4000)
            b[where] ^= rng.randint(1, 255)
        out.append((f"flip{i}", bytes(b)))
    for i in range(15):
        out.append((f"cut{i}", data[: rng.randrange(len(data))]))
    for i in range(110):
        out.append((f"json{i}", write_glb(_mutate_json(doc, rng), binary)))
    return out


def test_mutation_corpus(glb, base, tmp_path) -> None:
    doc, binary = glb
    data = (base / "planet.glb").read_bytes()
    refused = flagged = 0
    for name, mutant in corpus(doc, binary, data):
        found = check_file(tmp_path / name, mutant)
        flagged += bool(found)
        refused += preview_read(tmp_path / name / "planet.glb") is not None
    # Most mutants are broken in a way both see; none crashed either (asserted above).
    assert flagged >= 100 and refused >= 80, (flagged, refused)


# --- worst cases, in a process under a memory limit ---------------------------------

LIMIT = 3 << 30  # address space for the whole process: Python, numpy and planetbake fit


def _huge_accessor(doc: dict, binary: bytes) -> tuple[dict, bytes]:
    doc["accessors"].append({"componentType": 5126, "count": 2**28, "type": "VEC3"})
    doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = len(doc["accessors"]) - 1
    return doc, binary


def _unused_accessor(doc: dict, binary: bytes) -> tuple[dict, bytes]:
    doc["accessors"].append({"componentType": 5126, "count": 2**28, "type": "MAT4"})
    return doc, binary


def _huge_instances(doc: dict, binary: bytes) -> tuple[dict, bytes]:
    for acc in _instancing(doc).values():
        doc["accessors"][acc].pop("bufferView")
        doc["accessors"][acc]["count"] = 2**27
    return doc, binary


def _many_lods(doc: dict, binary: bytes) -> tuple[dict, bytes]:
    first = len(doc["nodes"])
    doc["nodes"] += [{"mesh": 0} for _ in range(100_000)]
    doc["nodes"][0]["extensions"]["MSFT_lod"]["ids"] = list(range(first, first + 100_000))
    return doc, binary


def _lod_chains(doc: dict, binary: bytes) -> tuple[dict, bytes]:
    """100k nodes, each its own two-level chain: linear, then over the budget."""
    n = len(doc["nodes"])
    doc["nodes"] += [
        {"mesh": 0, "extensions": {"MSFT_lod": {"ids": [n + 2 * i + 1]}}}
        if i % 2 == 0
        else {"mesh": 1}
        for i in range(100_000)
    ]
    for i in range(0, 100_000, 2):
        doc["nodes"][n + i]["extensions"]["MSFT_lod"]["ids"] = [n + i + 1]
    doc["scenes"][0]["nodes"] += list(range(n, n + 100_000, 2))
    return doc, binary


def _sparse(doc: dict, binary: bytes) -> tuple[dict, bytes]:
    acc = doc["accessors"][_attr(doc, "planet", "POSITION")]
    acc["sparse"] = {
        "count": 2**31,
        "indices": {"bufferView": 0, "componentType": 5125},
        "values": {"bufferView": 0},
    }
    return doc, binary


WORST = {
    "accessor_2e28": _huge_accessor,
    "unused_accessor_2e28": _unused_accessor,
    "instances_2e27": _huge_instances,
    "msft_lod_100k": _many_lods,
    "lod_chains_100k": _lod_chains,
    "sparse_2e31": _sparse,
}


def _run_limited(*args: str) -> subprocess.CompletedProcess:
    code = (
        "import resource, sys\n"
        f"resource.setrlimit(resource.RLIMIT_AS, ({LIMIT}, {LIMIT}))\n"
        "from planetbake.cli import main\n"
        f"sys.argv = ['planetbake', *{list(args)!r}]\n"
        "main()\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=False,
    )


@pytest.mark.parametrize("case", sorted(WORST))
def test_worst_cases_under_a_memory_limit(glb, base, tmp_path, case: str) -> None:
    assert READ_BUDGET < LIMIT
    doc, binary = WORST[case](copy.deepcopy(glb[0]), glb[1])
    folder = tmp_path / "bake"
    shutil.copytree(base, folder)
    (folder / "planet.glb").write_bytes(write_glb(doc, binary))
    rehash(folder, "planet.glb")
    checked = _run_limited("check", str(folder), "-q")
    assert checked.returncode == 1, (checked.returncode, checked.stderr[-2000:])
    assert "Traceback" not in checked.stderr and "could not be checked" not in checked.stdout
    assert "FAIL planet.glb: " in checked.stdout
    shown = _run_limited("preview", str(folder / "planet.glb"), "-o", str(tmp_path / "p.png"))
    assert shown.returncode == 2, (shown.returncode, shown.stderr[-2000:])
    assert shown.stdout == "" and len(shown.stderr.strip().splitlines()) == 1, shown.stderr
    assert shown.stderr.startswith(f"planetbake: error: {folder / 'planet.glb'}: ")
    assert not (tmp_path / "p.png").exists()


# --- bake folders: symlinks, FIFOs, URIs out of the folder, deep manifests ----------


def _gltf_folder(base: Path, tmp_path: Path) -> Path:
    """The base bake with planet.gltf + planet.bin beside it (the .bin a real file)."""
    folder = tmp_path / "bake"
    shutil.copytree(base, folder)
    doc, binary = read_glb((base / "planet.glb").read_bytes())
    doc["buffers"] = [{"uri": "planet.bin", "byteLength": len(binary)}]
    (folder / "planet.bin").write_bytes(binary)
    (folder / "planet.gltf").write_text(json.dumps(doc))
    return folder


def _findings(folder: Path, file: str) -> list[str]:
    report = check_folder(folder)
    lines = [f"{f.element}: {f.message}" for f in report.findings if f.file == file]
    assert not any("could not be checked" in x for x in lines), lines
    return lines


def test_gltf_copy_of_the_bake_passes(base, tmp_path) -> None:
    folder = _gltf_folder(base, tmp_path)
    assert _findings(folder, "planet.gltf") == []
    assert preview_read(folder / "planet.gltf") is None


def test_buffer_symlink_out_of_the_folder_is_not_read(base, tmp_path) -> None:
    folder = _gltf_folder(base, tmp_path)
    (folder / "planet.bin").unlink()
    (folder / "planet.bin").symlink_to("/etc/passwd")
    found = _findings(folder, "planet.gltf")
    assert any(x.startswith("/buffers/0/uri: URI 'planet.bin': resolves outside") for x in found)
    assert "root:" not in "".join(found)
    message = preview_read(folder / "planet.gltf")
    assert message is not None and "resolves outside" in message


@pytest.mark.parametrize(
    ("uri", "why"),
    [("http://example.com/x.bin", "leaves the machine"), ("/etc/passwd", "is an absolute path"),
     ("../../etc/passwd", "climbs out of the folder"), ("file:///etc/passwd", "leaves the machine")],
)  # fmt: skip
def test_uris_that_leave_the_folder(base, tmp_path, uri: str, why: str) -> None:
    folder = _gltf_folder(base, tmp_path)
    doc = json.loads((folder / "planet.gltf").read_text())
    doc["buffers"][0]["uri"] = uri
    doc["images"] = [{"uri": uri}]
    (folder / "planet.gltf").write_text(json.dumps(doc))
    found = _findings(folder, "planet.gltf")
    assert any(x.startswith("/buffers/0/uri: ") and why in x for x in found), found
    assert any(x.startswith("/images/0/uri: ") and why in x for x in found), found


def test_images_are_decoded(base, tmp_path) -> None:
    folder = _gltf_folder(base, tmp_path)
    doc = json.loads((folder / "planet.gltf").read_text())
    png = (ROOT / "tests" / "golden" / "ice.png").read_bytes()
    (folder / "good.png").write_bytes(png)
    (folder / "cut.png").write_bytes(png[: len(png) // 2])
    (folder / "liar.png").write_bytes(png[:8] + b"garbage" * 40)
    (folder / "passwd.png").symlink_to("/etc/passwd")
    doc["images"] = [{"uri": n} for n in ("good.png", "cut.png", "liar.png", "passwd.png")]
    doc["images"].append({"uri": "data:image/png;base64,iVBORw0KGgo="})  # a signature only
    (folder / "planet.gltf").write_text(json.dumps(doc))
    found = _findings(folder, "planet.gltf")
    assert not any(x.startswith("/images/0") for x in found), found
    for i in (1, 2, 4):
        assert any(x.startswith(f"/images/{i}: ") for x in found), (i, found)
    assert any(x.startswith("/images/3/uri: ") and "resolves outside" in x for x in found)


def test_manifest_entry_symlink_and_fifo(base, tmp_path) -> None:
    folder = tmp_path / "bake"
    shutil.copytree(base, folder)
    (folder / "planet_LOD1.glb").unlink()
    (folder / "planet_LOD1.glb").symlink_to("/etc/passwd")
    os.mkfifo(folder / "stray.glb")  # not listed: found by the folder scan
    os.mkfifo(folder / "stray.usdc")  # usd-core is never handed a FIFO
    manifest = json.loads((folder / "manifest.json").read_text())
    os.mkfifo(folder / "pipe.bin")
    manifest["files"].append({"path": "pipe.bin", "bytes": 0, "sha256": "0" * 64})
    manifest["files"].append({"path": "x" * 5000, "bytes": 0, "sha256": "0" * 64})
    (folder / "manifest.json").write_text(json.dumps(manifest))
    code = "from planetbake.cli import main; main()"
    proc = subprocess.run(
        [sys.executable, "-c", code, "check", str(folder)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        check=False,
    )
    assert proc.returncode == 1, proc.stderr[-2000:]
    out = proc.stdout
    assert "FAIL planet_LOD1.glb: manifest.json#/files/" in out and "resolves outside" in out
    assert "root:x:0:0" not in out
    assert "FAIL stray.glb: " in out and "FAIL pipe.bin: " in out and "FAIL stray.usdc: " in out
    assert "not a regular file" in out
    assert "is not a path inside the folder" in out
    assert "Traceback" not in proc.stderr


def test_deep_manifest_is_a_finding(base, tmp_path) -> None:
    folder = tmp_path / "bake"
    shutil.copytree(base, folder)
    (folder / "manifest.json").write_text("[" * 100_000 + "]" * 100_000)
    found = [f.message for f in check_folder(folder).findings if f.file == "manifest.json"]
    assert found and "nests 100000 levels deep" in found[0]


def test_deep_gltf_json_is_a_finding(base, tmp_path) -> None:
    doc = {"asset": {"version": "2.0", "extras": json.loads("[" * 60 + "]" * 60)}}
    deep = json.dumps(doc).replace("[]", "[" * 50_000 + "]" * 50_000)
    (tmp_path / "deep").mkdir()
    (tmp_path / "deep" / "planet.gltf").write_text(deep)
    found = check_file(tmp_path / "deep", deep.encode(), "planet.gltf")
    assert any("nests" in x and "levels deep" in x for x in found), found
    assert "levels deep" in (preview_read(tmp_path / "deep" / "planet.gltf") or "")


# --- tampered LOD metadata, roles and colliders through `check` (issue 26) ------------


def _node(doc: dict, name: str) -> int:
    return next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == name)


def _lod_ids(doc: dict, name: str = "planet") -> list:
    return doc["nodes"][_node(doc, name)]["extensions"]["MSFT_lod"]["ids"]


def _alternate_lists(doc: dict, which: int) -> None:
    """The planet's alternate ``which`` gets an MSFT_lod list naming the planet."""
    owner = _node(doc, "planet")
    alt = _lod_ids(doc)[which]
    doc["nodes"][alt].setdefault("extensions", {})["MSFT_lod"] = {"ids": [owner]}


def _coverage(value):
    def tamper(doc: dict) -> None:
        doc["nodes"][_node(doc, "planet")]["extras"]["MSFT_screencoverage"] = value

    return tamper


def _role(value):
    def tamper(doc: dict) -> None:
        doc["nodes"][_node(doc, "planet")]["extras"]["role"] = value

    return tamper


def _index_stride(doc: dict) -> None:
    # A tight uint16 index view read with a stride of 4, its count halved so that
    # every byte range still fits: only the stride itself is wrong.
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            if "indices" in prim:
                acc = doc["accessors"][prim["indices"]]
                acc["count"] = acc["count"] // 2 // 3 * 3
                acc.pop("min", None), acc.pop("max", None)
                doc["bufferViews"][acc["bufferView"]]["byteStride"] = 4
                return


def _rename_collider(old: str, new: str):
    def tamper(doc: dict) -> None:
        node = next(
            n for n in doc["nodes"] if n.get("extras", {}).get("role") == "collider"
            and n["name"].startswith(old)
        )  # fmt: skip
        node["name"] = new + node["name"][len(old) :]

    return tamper


LOD_TAMPERS = {
    # target, tamper, a words every run must find
    "alternate-lists-its-owner": ("generic", lambda d: _alternate_lists(d, 0), "a cycle"),
    "last-alternate-lists-owner": ("generic", lambda d: _alternate_lists(d, -1), "a cycle"),
    "unity-alternate-lists-owner": ("unity", lambda d: _alternate_lists(d, 0), "a cycle"),
    "owner-lists-itself": ("generic", lambda d: _lod_ids(d).append(_node(d, "planet")),
                           "names the node itself"),
    "two-owners-of-one-level": ("generic", lambda d: d["nodes"][_lod_ids(d)[0]].setdefault(
        "extensions", {}).__setitem__("MSFT_lod", {"ids": [_lod_ids(d)[1]]}), "already a level"),
    "coverage-strings": ("generic", _coverage(["a", "b", "c", "d"]), "not a screen coverage"),
    "coverage-booleans": ("generic", _coverage([True, False, False, False]),
                          "not a screen coverage"),
    "coverage-increasing": ("generic", _coverage([0.0, 0.125, 0.25, 0.5]), "not below LOD0's"),
    "coverage-flat": ("generic", _coverage([0.5, 0.5, 0.25, 0.0]), "not below LOD0's"),
    "coverage-a-million": ("generic", _coverage([0.5] * 1_000_000), "1,000,000 entries"),
    "coverage-too-few": ("generic", _coverage([0.5]), "holds 1 entries for 4 levels"),
    "coverage-over-one": ("generic", _coverage([2.0, 1.0, 0.5, 0.0]), "not a screen coverage"),
    "coverage-negative": ("generic", _coverage([0.5, 0.25, 0.1, -1.0]), "not a screen coverage"),
    "coverage-not-a-list": ("generic", _coverage(0.5), "not a list"),
    "godot-coverage-increasing": ("godot", _coverage([0.0, 0.125, 0.25, 0.5]), "not below"),
    "index-view-stride": ("generic", _index_stride, "must be tightly packed"),
    "role-unknown": ("generic", _role("planett"), "expected one of planet, ocean"),
    "role-a-number": ("generic", _role(7), "expected one of planet, ocean"),
    "role-a-list": ("unity", _role(["planet"]), "expected one of planet, ocean"),
    "lod-a-string": ("godot", lambda d: d["nodes"][_node(d, "planet_LOD1")]["extras"]
                     .__setitem__("lod", "1"), "expected a level 0.."),
    "godot-planet-collider-to-ocean": ("godot", _rename_collider("planet-", "ocean-"),
                                       "names 'ocean' but is under"),
    "godot-rock-collider-to-planet": ("godot", _rename_collider("rock_0-", "planet-"),
                                      "names 'planet' but is under"),
    "unreal-planet-collider-to-ocean": ("unreal", _rename_collider("UCX_planet_", "UCX_ocean_"),
                                        "none of the manifest's collider pieces"),
    "unreal-rock-collider-to-planet": ("unreal", _rename_collider("UCX_rock_0_", "UCX_planet_"),
                                       "its world transform is not its body node"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(LOD_TAMPERS))
def test_tampered_lod_metadata_is_a_finding(target_bake, tmp_path, case: str) -> None:
    target, tamper, words = LOD_TAMPERS[case]
    source = target_bake("default", target)
    folder = tmp_path / "bake"
    folder.mkdir()
    shutil.copy(source / "manifest.json", folder)
    doc, binary = read_glb((source / "planet.glb").read_bytes())
    tamper(doc)
    (folder / "planet.glb").write_bytes(write_glb(doc, binary))
    lines = _main_file_findings(folder)
    assert any(words in x for x in lines), lines[:5]
    assert not any("could not be checked" in x for x in lines), lines[:5]
    assert all(len(x) < 2000 for x in lines)


def _main_file_findings(folder: Path) -> list[str]:
    """What ``check`` finds in the bake's planet.glb, with the manifest's promise and
    levels, as ``check_folder`` checks it (its other files and the USD left out)."""
    manifest = json.loads((folder / "manifest.json").read_text())
    runs, gf = check_gltf(folder, "planet.glb", Facts())
    if gf is not None:
        runs += target_runs("planet.glb", gf, manifest, len(manifest["lods"]))
    return [f.line() for r in runs for f in r.findings]


@pytest.mark.parametrize("target", ["generic", "unity", "godot", "unreal"])
def test_the_untampered_bakes_of_those_targets_pass(target_bake, target: str) -> None:
    assert _main_file_findings(target_bake("default", target)) == []
