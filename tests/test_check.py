"""`planetbake check`: passes fresh output, fails with the right message on each defect."""

from __future__ import annotations

import hashlib
import json
import shutil
import struct
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from planetbake.assets.clouds import cloud
from planetbake.assets.rocks import rock
from planetbake.bake_folder import write_outputs
from planetbake.check import check_folder
from planetbake.check import geometry as geo
from planetbake.gltf.schema import validate
from planetbake.materials import Material
from planetbake.pipeline import bake
from planetbake.preset import builtin_path, load_preset
from planetbake.preset.loader import with_overrides
from planetbake.scene import MeshNode, Role, Scene, make_instancer
from planetbake.terrain.height import sea_altitude
from tests.helpers import run_cli
from tests.test_gltf import read_glb

# Bakes through the CLI or in fresh processes, seconds each: the bake stage (pytest -m bake).
pytestmark = pytest.mark.bake

ROCK_SCALE, CLOUD_RADIUS = 0.03, 1.25


def up_quaternions(n: np.ndarray) -> np.ndarray:
    """(k, 4) xyzw unit quaternions turning +Y onto the unit vectors ``n`` (k, 3)."""
    q = np.stack([n[:, 2], np.zeros(len(n)), -n[:, 0], 1.0 + n[:, 1]], axis=1)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def instanced_scene(
    preset_name: str = "earthlike",
    lod: int = 4,
    names: tuple[str, str] = ("rocks", "clouds"),
    airborne: Role = Role.AIRBORNE,
) -> tuple[Scene, object]:
    """A real bake plus rocks standing on land triangles of LOD0 and clouds at 1.25 radii.

    names: of the rock and cloud instancers; airborne: the clouds' role (AIRBORNE or RING).
    """
    preset = with_overrides(load_preset(builtin_path(preset_name)), lod=lod)
    scene = bake(preset)
    tri = scene.node("planet").mesh.triangles().astype(np.float64)
    centres = tri.mean(axis=1)
    sea = sea_altitude(preset.planet.radius, preset.terrain.params())
    land = np.flatnonzero(np.linalg.norm(centres, axis=1) > sea * 1.01)[::7][:40]
    pos = centres[land]
    up = pos / np.linalg.norm(pos, axis=1, keepdims=True)
    rocks = make_instancer(
        names[0],
        (MeshNode("rock_0", rock(rng=1), "rock"),),
        np.zeros(len(pos)),
        pos,
        up_quaternions(up),
        np.full((len(pos), 3), ROCK_SCALE),
        role=Role.GROUND,
    )
    d = np.random.default_rng(2).normal(size=(12, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    clouds = make_instancer(
        names[1],
        (MeshNode("cloud_0", cloud(rng=1), "cloud"),),
        np.zeros(12),
        d * CLOUD_RADIUS,
        up_quaternions(d),
        np.full((12, 3), 0.08),
        role=airborne,
    )
    materials = {
        **scene.materials,
        "rock": Material("rock", diffuse=(0.3, 0.28, 0.25)),
        "cloud": Material("cloud", diffuse=(1.0, 1.0, 1.0), opacity=0.85),
    }
    return replace(scene, instancers=(rocks, clouds), materials=materials), preset


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> Path:
    """earthlike at level 4: glb (with MSFT_lod and per-LOD files) and usdc."""
    root = tmp_path_factory.mktemp("check")
    result = run_cli("build", "--preset", "earthlike", "--lod", "4", "-o", str(root), "-q")
    assert result.exit_code == 0, result.output
    return root / "earthlike"


@pytest.fixture(scope="module")
def instanced(tmp_path_factory) -> Path:
    """The same bake with rocks and clouds (EXT_mesh_gpu_instancing, PointInstancer)."""
    scene, preset = instanced_scene()
    return write_outputs(scene, preset, tmp_path_factory.mktemp("instanced")).folder


def copy(src: Path, tmp_path: Path) -> Path:
    dst = tmp_path / src.name
    shutil.copytree(src, dst)
    return dst


def rehash(folder: Path, rel: str) -> None:
    """Make the manifest agree with ``rel`` again, so only the defect under test shows."""
    path = folder / "manifest.json"
    manifest = json.loads(path.read_text())
    data = (folder / rel).read_bytes()
    for entry in manifest["files"]:
        if entry["path"] == rel:
            entry.update(bytes=len(data), sha256=hashlib.sha256(data).hexdigest())
    path.write_text(json.dumps(manifest, indent=2) + "\n")


def write_glb(doc: dict, binary: bytes, *, align: int = 4, length: bool = True) -> bytes:
    """A GLB as planetbake writes it: JSON padded with spaces, BIN with zeros, both
    chunks' data at multiples of ``align`` bytes (4; tiles.glb's 8, as
    EXT_structural_metadata asks); ``length``: the buffer's byteLength is the BIN
    chunk's (False: as ``doc`` says, for a truncated buffer)."""
    binary = binary + b"\0" * ((-len(binary)) % align)
    if length:
        doc = {**doc, "buffers": [{"byteLength": len(binary)}]}
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * ((-(len(js) + 20)) % align)
    total = 28 + len(js) + len(binary)
    return (
        struct.pack("<4sII", b"glTF", 2, total)
        + struct.pack("<I4s", len(js), b"JSON")
        + js
        + struct.pack("<I4s", len(binary), b"BIN\0")
        + binary
    )


def edit_accessor(doc: dict, binary: bytearray, index: int, fn) -> None:
    """Replace float accessor ``index``'s data by ``fn(array)`` (same size), in place;
    min and max follow the new data."""
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    width = {"VEC3": 3, "VEC4": 4}[acc["type"]]
    start = view["byteOffset"] + acc.get("byteOffset", 0)
    n = acc["count"] * width
    a = np.frombuffer(bytes(binary[start : start + 4 * n]), np.float32).reshape(-1, width).copy()
    a = np.ascontiguousarray(fn(a), dtype=np.float32)
    assert a.size == n
    binary[start : start + 4 * n] = a.tobytes()
    if "min" in acc:
        acc["min"] = [float(x) for x in np.nanmin(a, axis=0)]
        acc["max"] = [float(x) for x in np.nanmax(a, axis=0)]


def tamper_glb(folder: Path, rel: str, fn) -> None:
    """Rewrite the glb ``rel`` through ``fn(doc, binary)`` and re-hash it in the manifest."""
    doc, binary = read_glb((folder / rel).read_bytes())
    binary = bytearray(binary)
    fn(doc, binary)
    (folder / rel).write_bytes(write_glb(doc, bytes(binary)))
    rehash(folder, rel)


def planet_attr(doc: dict, name: str, node: str = "planet") -> int:
    n = next(n for n in doc["nodes"] if n.get("name") == node)
    return doc["meshes"][n["mesh"]]["primitives"][0]["attributes"][name]


def failing(report) -> dict[tuple[str, str], list[str]]:
    """(check, file) -> the failing messages, with their elements."""
    out: dict[tuple[str, str], list[str]] = {}
    for f in report.findings:
        out.setdefault((f.check, f.file), []).append(f"{f.element}: {f.message}")
    return out


def test_fresh_output_passes(fresh: Path) -> None:
    report = check_folder(fresh)
    assert report.ok, report.to_text()
    checks = {r.check for r in report.runs}
    assert {
        "manifest.files",
        "manifest.lods",
        "gltf.schema",
        "gltf.references",
        "gltf.extensions",
        "gltf.buffers",
        "gltf.accessors",
        "gltf.lod_files",
        "geometry.manifold",
        "geometry.orientation",
        "geometry.lod_nesting",
        "geometry.bounds",
        "usd.validators",
        "usd.geometry",
    } <= checks
    files = report.files()
    assert "planet.glb" in files and "planet.usdc" in files and "assets/planet_planet.usdc" in files


def test_instanced_output_passes(instanced: Path) -> None:
    doc, _ = read_glb((instanced / "planet.glb").read_bytes())
    assert "EXT_mesh_gpu_instancing" in doc["extensionsUsed"]
    report = check_folder(instanced)
    assert report.ok, report.to_text()


@pytest.mark.parametrize("preset", ["desert", "archipelago"])
def test_other_presets_pass(tmp_path: Path, preset: str) -> None:
    result = run_cli("build", "--preset", preset, "--lod", "3", "-o", str(tmp_path), "-q")
    assert result.exit_code == 0
    report = check_folder(tmp_path / preset)
    assert report.ok, report.to_text()


def test_cli_exit_status_and_reports(fresh: Path, tmp_path: Path) -> None:
    junit = tmp_path / "report.xml"
    result = run_cli("check", str(fresh), "--junit", str(junit))
    assert result.exit_code == 0, result.output
    assert result.output.strip().endswith("files)") and ": ok (" in result.output
    suites = ET.parse(junit).getroot()
    assert suites.tag == "testsuites" and suites.get("failures") == "0"
    cases = suites.findall("./testsuite/testcase")
    assert len(cases) == int(suites.get("tests")) > 20
    result = run_cli("check", str(fresh), "--json")
    data = json.loads(result.output)
    assert data["ok"] is True and data["findings"] == [] and data["checks"] == len(cases)
    result = run_cli("check", str(tmp_path / "nowhere"))
    assert result.exit_code == 2 and "no such folder" in result.output


def test_truncated_glb(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)
    data = (folder / "planet_LOD1.glb").read_bytes()
    (folder / "planet_LOD1.glb").write_bytes(data[: len(data) // 2])
    junit = tmp_path / "report.xml"
    result = run_cli("check", str(folder), "--junit", str(junit))
    assert result.exit_code == 1
    found = failing(check_folder(folder))
    container = found[("gltf.container", "planet_LOD1.glb")]
    assert any(m.startswith("header: declares") and "(truncated)" in m for m in container)
    assert any("expected" in m for m in found[("manifest.files", "planet_LOD1.glb")])
    assert "FAIL planet_LOD1.glb: header: declares" in result.output
    failures = ET.parse(junit).getroot().findall(".//failure")
    assert any("truncated" in (f.text or "") for f in failures)


def test_flipped_byte(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)
    data = bytearray((folder / "planet.glb").read_bytes())
    data[len(data) // 2] ^= 0x01
    (folder / "planet.glb").write_bytes(bytes(data))
    report = check_folder(folder)
    (message,) = failing(report)[("manifest.files", "planet.glb")]
    assert message.startswith("manifest.json#/files/")
    assert "sha256 is" in message and "the file changed after the bake" in message


def test_missing_file(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)
    (folder / "planet_LOD2.glb").unlink()
    listed = [f["path"] for f in json.loads((folder / "manifest.json").read_text())["files"]]
    report = check_folder(folder)
    assert failing(report) == {
        ("manifest.files", "planet_LOD2.glb"): [
            f"manifest.json#/files/{listed.index('planet_LOD2.glb')}: listed in the manifest "
            "but missing from the folder"
        ]
    }


def test_flipped_normals(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)

    def flip(doc, binary):
        edit_accessor(doc, binary, planet_attr(doc, "NORMAL"), lambda a: -a)

    tamper_glb(folder, "planet.glb", flip)
    found = failing(check_folder(folder))
    assert list(found) == [("geometry.orientation", "planet.glb")]
    (message,) = found[("geometry.orientation", "planet.glb")]
    doc, _ = read_glb((folder / "planet.glb").read_bytes())
    assert message.startswith(f"/accessors/{planet_attr(doc, 'NORMAL')}: planet (LOD0): NORMAL")
    assert "points against the winding in 5120 of 5120 triangles" in message
    assert "expected normals on the outer side" in message


def test_flipped_smooth_normals(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)

    def flip(doc, binary):
        edit_accessor(doc, binary, planet_attr(doc, "NORMAL", "ocean"), lambda a: -a)

    tamper_glb(folder, "planet.glb", flip)
    (message,) = failing(check_folder(folder))[("geometry.orientation", "planet.glb")]
    assert "ocean: NORMAL points against the winding in 20480 of 20480 triangles" in message


def test_reversed_winding(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)

    def reverse(doc, binary):
        for attr in ("POSITION", "NORMAL", "COLOR_0"):
            edit_accessor(
                doc,
                binary,
                planet_attr(doc, attr, "planet_LOD0"),
                lambda a: a.reshape(-1, 3, a.shape[1])[:, [0, 2, 1]].reshape(-1, a.shape[1]),
            )

    tamper_glb(folder, "planet_LOD0.glb", reverse)
    found = failing(check_folder(folder))
    messages = found[("geometry.orientation", "planet_LOD0.glb")]
    assert any("5120 of 5120 triangles face the centre" in m for m in messages)
    assert any("expected counter-clockwise winding, facing outwards" in m for m in messages)
    assert ("gltf.lod_files", "planet_LOD0.glb") in found  # no longer the main file's LOD0


def test_hole_in_the_planet(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)

    def drop_last_triangle(doc, binary):
        node = next(n for n in doc["nodes"] if n["name"] == "planet")
        for index in doc["meshes"][node["mesh"]]["primitives"][0]["attributes"].values():
            acc = doc["accessors"][index]
            acc["count"] -= 3
            if acc["componentType"] == 5126:  # not _BIOME (earthlike has a climate)
                edit_accessor(doc, binary, index, lambda a: a)  # min / max of what is left

    tamper_glb(folder, "planet.glb", drop_last_triangle)
    found = failing(check_folder(folder))
    (message,) = found[("geometry.manifold", "planet.glb")]
    assert message.startswith(
        "/meshes/0/primitives/0: planet (LOD0) is not closed: "
        "3 boundary edges (a hole), first from ("
    )
    assert message.endswith("expected every edge shared by exactly two triangles")
    # The manifest's counts and the per-LOD file now disagree with planet.glb too.
    assert ("manifest.lods", "manifest.json") in found
    assert ("gltf.lod_files", "planet_LOD0.glb") in found


def test_nan_vertex(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)

    def poison(doc, binary):
        def fn(a):
            a[100, 1] = np.nan
            return a

        edit_accessor(doc, binary, planet_attr(doc, "POSITION"), fn)

    tamper_glb(folder, "planet.glb", poison)
    found = failing(check_folder(folder))
    (tri,) = found[("geometry.triangles", "planet.glb")]
    assert tri.startswith(
        "/accessors/0: planet (LOD0): 1 of 5120 triangles have a NaN or "
        "infinite corner, first triangle 33 = ("
    )
    assert tri.endswith("expected finite positions")
    (acc,) = found[("gltf.accessors", "planet.glb")]
    assert acc.startswith(
        "/accessors/0: 1 of 15360 elements hold NaN or infinity, first element 100 = ("
    )


def test_instance_floating_above_the_ground(instanced: Path, tmp_path: Path) -> None:
    folder = copy(instanced, tmp_path)
    doc, _ = read_glb((folder / "planet.glb").read_bytes())
    node = next(i for i, n in enumerate(doc["nodes"]) if n["name"] == "rocks_rock_0")
    translation = doc["nodes"][node]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"][
        "TRANSLATION"
    ]

    def lift(doc, binary):
        def fn(a):
            a[3] *= 1.2  # 0.2 radii up
            return a

        edit_accessor(doc, binary, translation, fn)

    tamper_glb(folder, "planet.glb", lift)
    found = failing(check_folder(folder))
    assert list(found) == [("geometry.instances", "planet.glb")]
    (message,) = found[("geometry.instances", "planet.glb")]
    pointer = f"/nodes/{node}/extensions/EXT_mesh_gpu_instancing/attributes/TRANSLATION"
    assert message.startswith(
        f"{pointer}: rocks_rock_0: 1 of 40 instances float above the surface, first instance 3 at ("
    )
    assert "expected on the LOD0 surface within" in message


def test_instance_under_the_sea(instanced: Path, tmp_path: Path) -> None:
    folder = copy(instanced, tmp_path)
    doc, binary = read_glb((folder / "planet.glb").read_bytes())
    node = next(i for i, n in enumerate(doc["nodes"]) if n["name"] == "rocks_rock_0")
    attrs = doc["nodes"][node]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]
    planet = np.frombuffer(
        binary,
        np.float32,
        15360 * 3,
        doc["bufferViews"][doc["accessors"][0]["bufferView"]]["byteOffset"],
    )
    tri = planet.reshape(-1, 3, 3).astype(np.float64)
    centres = tri.mean(axis=1)
    wet = centres[np.argmin(np.linalg.norm(centres, axis=1))]  # the deepest sea floor

    def sink(doc, binary):
        def fn(a):
            a[0] = wet
            return a

        edit_accessor(doc, binary, attrs["TRANSLATION"], fn)

    tamper_glb(folder, "planet.glb", sink)
    (message,) = failing(check_folder(folder))[("geometry.instances", "planet.glb")]
    assert "1 of 40 instances stand under the sea, first instance 0" in message


@pytest.fixture(scope="module")
def tricky(tmp_path_factory) -> Path:
    """Names that lie: the ground rocks are called "ring", the ring rocks "planet_belt"."""
    scene, preset = instanced_scene(names=("ring", "planet_belt"), airborne=Role.RING)
    preset = with_overrides(preset, formats=("glb",))  # check/usd.py is not yet by role
    return write_outputs(scene, preset, tmp_path_factory.mktemp("tricky")).folder


def _instance_node(doc: dict, name: str) -> tuple[int, int]:
    """(node index, TRANSLATION accessor) of the instancing node ``name``."""
    node = next(i for i, n in enumerate(doc["nodes"]) if n["name"] == name)
    return node, doc["nodes"][node]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"][
        "TRANSLATION"
    ]


def _move_instance(folder: Path, name: str, index: int, factor: float) -> int:
    """Scale instance ``index`` of node ``name``'s distance from the centre by ``factor``."""
    doc, _ = read_glb((folder / "planet.glb").read_bytes())
    node, translation = _instance_node(doc, name)

    def fn(a):
        a[index] *= factor
        return a

    tamper_glb(folder, "planet.glb", lambda d, b: edit_accessor(d, b, translation, fn))
    return node


def test_roles_not_names_decide_the_checks(tricky: Path, tmp_path: Path) -> None:
    doc, _ = read_glb((tricky / "planet.glb").read_bytes())
    roles = {n["name"]: n["extras"]["role"] for n in doc["nodes"]}
    assert roles["ring"] == roles["ring_rock_0"] == "ground"
    assert roles["planet_belt"] == roles["planet_belt_cloud_0"] == "ring"
    assert roles["planet"] == "planet" and roles["ocean"] == "ocean"
    assert check_folder(tricky).ok  # the "planet_belt" rocks in orbit are no planet
    folder = copy(tricky, tmp_path)
    _move_instance(folder, "ring_rock_0", 5, 0.8)  # the ground rock named "ring" sinks
    (message,) = failing(check_folder(folder))[("geometry.instances", "planet.glb")]
    assert "ring_rock_0: 1 of 40 instances are sunk below the surface, first instance 5" in message


def test_instance_sunk_below_the_surface(instanced: Path, tmp_path: Path) -> None:
    folder = copy(instanced, tmp_path)
    node = _move_instance(folder, "rocks_rock_0", 2, 0.85)
    found = failing(check_folder(folder))
    assert list(found) == [("geometry.instances", "planet.glb")]
    (message,) = found[("geometry.instances", "planet.glb")]
    pointer = f"/nodes/{node}/extensions/EXT_mesh_gpu_instancing/attributes/TRANSLATION"
    assert message.startswith(
        f"{pointer}: rocks_rock_0: 1 of 40 instances are sunk below "
        "the surface, first instance 2 at ("
    )
    assert " below it (radius " in message


def test_cloud_inside_the_planet(instanced: Path, tmp_path: Path) -> None:
    folder = copy(instanced, tmp_path)
    _move_instance(folder, "clouds_cloud_0", 4, 0.5)  # 1.25 radii down to 0.625
    (message,) = failing(check_folder(folder))[("geometry.instances", "planet.glb")]
    assert message.endswith("expected above the ground")
    assert (
        "clouds_cloud_0: 1 of 12 instances are inside the planet, first instance 4 at "
        "radius 0.625" in message
    )


def test_ring_rock_inside_the_planet(tricky: Path, tmp_path: Path) -> None:
    folder = copy(tricky, tmp_path)
    _move_instance(folder, "planet_belt_cloud_0", 7, 0.4)
    (message,) = failing(check_folder(folder))[("geometry.instances", "planet.glb")]
    assert (
        "planet_belt_cloud_0: 1 of 12 instances are inside the planet, first instance 7" in message
    )


def test_undeclared_extension_and_schema(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)

    def undeclare(doc, binary):
        doc["extensionsUsed"].remove("MSFT_lod")
        del doc["asset"]["version"]
        doc["accessors"][0]["componentType"] = 5127

    tamper_glb(folder, "planet.glb", undeclare)
    found = failing(check_folder(folder))
    assert found[("gltf.extensions", "planet.glb")] == [
        "/nodes/0/extensions/MSFT_lod: extension MSFT_lod is present but not declared; "
        "expected it in extensionsUsed"
    ]
    schema = found[("gltf.schema", "planet.glb")]
    assert "/asset: required property 'version' is missing" in schema
    assert any(m.startswith("/accessors/0/componentType: 5127 is not one of") for m in schema)


def test_bounds_and_references(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)

    count = {}

    def break_it(doc, binary):
        def fn(a):
            a[0:3] *= 1.5  # one whole triangle, so it stays a closed surface
            return a

        edit_accessor(doc, binary, planet_attr(doc, "POSITION"), fn)
        count["materials"] = len(doc["materials"])
        doc["meshes"][1]["primitives"][0]["material"] = count["materials"] + 5
        doc["accessors"][0]["max"][0] += 1.0

    tamper_glb(folder, "planet.glb", break_it)
    found = failing(check_folder(folder))
    bounds = found[("geometry.bounds", "planet.glb")]
    assert any("planet (LOD0): 3 vertices outside" in m and "max_deformation" in m for m in bounds)
    n = count["materials"]
    assert found[("gltf.references", "planet.glb")] == [
        f"/meshes/1/primitives/0/material: refers to materials[{n + 5}], but there are {n}"
    ]
    assert any(
        m.startswith("/accessors/0/max: is [") and "expected the exact maximum" in m
        for m in found[("gltf.accessors", "planet.glb")]
    )


def test_lod_nesting(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)

    def nudge(doc, binary):
        node = next(n for n in doc["nodes"] if n["name"] == "planet_LOD1")
        index = doc["meshes"][node["mesh"]]["primitives"][0]["attributes"]["POSITION"]

        def fn(a):
            a[0] *= np.float32(0.999)
            return a

        edit_accessor(doc, binary, index, fn)

    tamper_glb(folder, "planet.glb", nudge)
    found = failing(check_folder(folder))
    (message,) = found[("geometry.lod_nesting", "planet.glb")]
    assert message.startswith(
        "/nodes/1: planet_LOD1 (LOD1): 1 of 3840 vertices are not vertices of LOD0"
    )


def test_broken_usd_layer(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)
    path = folder / "assets" / "planet_ocean.usdc"
    path.write_bytes(path.read_bytes()[:1000])
    found = failing(check_folder(folder))
    assert any(
        "does not open as a USD stage" in m for m in found[("usd.open", "assets/planet_ocean.usdc")]
    )
    assert ("manifest.files", "assets/planet_ocean.usdc") in found


def test_missing_manifest(fresh: Path, tmp_path: Path) -> None:
    folder = copy(fresh, tmp_path)
    (folder / "manifest.json").unlink()
    assert failing(check_folder(folder)) == {
        ("manifest.files", "manifest.json"): [
            ": missing; expected the manifest.json every bake writes"
        ]
    }


# --- the pure functions -----------------------------------------------------------


def _octahedron(scale: float = 1.0) -> np.ndarray:
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]) * scale
    faces = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]
    return v[np.array(faces)].astype(np.float32)


def test_geometry_functions_on_an_octahedron() -> None:
    tri = _octahedron()
    verts, faces = geo.weld(tri)
    report = geo.edges(faces, len(verts))
    assert len(verts) == 6 and report.closed_manifold and report.euler == 2
    assert len(geo.inward_faces(tri)) == 0 and geo.signed_volume(tri) == pytest.approx(4 / 3)
    flipped = tri.copy()
    flipped[0] = flipped[0][[0, 2, 1]]
    verts, faces = geo.weld(flipped)
    assert len(geo.edges(faces, len(verts)).misoriented) == 3
    assert geo.inward_faces(flipped).tolist() == [0]
    verts, faces = geo.weld(tri[1:])
    assert len(geo.edges(faces, len(verts)).boundary) == 3
    d = np.array([[0.3, 0.3, 0.3], [0, 1, 0], [-1, -1, -1]], dtype=np.float64)
    r = geo.ground_radius(tri * 2, d)
    assert r[1] == pytest.approx(2.0) and r[0] == pytest.approx(2 / np.sqrt(3))
    assert r[2] == pytest.approx(2 / np.sqrt(3))
    assert geo.missing_vertices(tri[:2].reshape(-1, 3), tri.reshape(-1, 3)).size == 0


def test_schema_catches_dangling_references_and_cycles() -> None:
    doc = {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"children": [1]}, {"children": [0], "mesh": 3}],
        "unknown": 1,
    }
    problems = {(kind, pointer, message) for kind, pointer, message in validate(doc)}
    assert ("reference", "/nodes/1/mesh", "refers to meshes[3], but there are 0") in problems
    assert ("schema", "/unknown", "unexpected property") in problems
    assert any("cycle" in m for _, _, m in problems)


def test_usd_instances_and_points(instanced: Path, tmp_path: Path) -> None:
    from pxr import Sdf, Vt

    folder = copy(instanced, tmp_path)
    layer = Sdf.Layer.FindOrOpen(str(folder / "planet.usdc"))
    attr = layer.GetAttributeAtPath("/earthlike/rocks.positions")
    positions = np.array(attr.default)
    positions[3] *= 1.2
    attr.default = Vt.Vec3fArray.FromNumpy(positions.astype(np.float32))
    layer.Save()
    rehash(folder, "planet.usdc")
    asset = Sdf.Layer.FindOrOpen(str(folder / "assets" / "planet_ocean.usdc"))
    points = asset.GetAttributeAtPath("/ocean/Geom/mesh.points")
    values = np.array(points.default)
    values[7] = np.nan
    points.default = Vt.Vec3fArray.FromNumpy(values.astype(np.float32))
    asset.Save()
    rehash(folder, "assets/planet_ocean.usdc")
    found = failing(check_folder(folder))
    nan = "Geom/mesh.points: 1 points are NaN or infinite, first point 7 = (nan, nan, nan); "
    assert found == {
        ("usd.geometry", "assets/planet_ocean.usdc"): [f"/ocean/{nan}expected finite numbers"],
        ("usd.geometry", "planet.usdc"): [
            f"/earthlike/ocean/{nan}expected finite numbers",
            "/earthlike/rocks.positions: 1 of 40 instances are off the planet's surface, first "
            "instance 3 +0.2064 from it; expected on the LOD0 surface",
        ],
    }
