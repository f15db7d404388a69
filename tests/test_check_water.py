"""`planetbake check` holds the water and the biomes (issue 23 item 4, check/water.py) on
real baked files: rivers descend along their _FLOW to the sea or a lake, lakes are flat
inside their basins, nothing on the ground stands in water, every biome value is named.
Each rule: a clean bake with climate, erosion and rivers passes; a file tampered to break
it fails with the rule's message and exit status 1 (glTF, and USD where the data is)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from planetbake.check import check_folder
from tests.helpers import run_cli
from tests.test_check import rehash, tamper_glb
from tests.test_gltf import read_glb
from tests.test_rivers import SPEC

pytestmark = pytest.mark.bake

WET = {"name": "wet", **SPEC, "erosion": {"steps": 2}}


def _bake(root: Path, *args: str) -> Path:
    preset = root / "wet.yaml"
    preset.write_text(json.dumps(WET))
    result = run_cli("build", str(preset), "-o", str(root / "out"), "-q", *args)
    assert result.exit_code == 0, result.output
    return root / "out" / "wet"


@pytest.fixture(scope="module")
def wet(tmp_path_factory) -> Path:
    """The generic target (glb, per-LOD files, usdc) of a planet with climate, erosion,
    rivers and lakes."""
    return _bake(tmp_path_factory.mktemp("wet"))


def copy(src: Path, tmp_path: Path) -> Path:
    dst = tmp_path / src.name
    shutil.copytree(src, dst)
    return dst


def _node_attr(doc: dict, role: str, name: str) -> int:
    node = next(n for n in doc["nodes"] if (n.get("extras") or {}).get("role") == role)
    return doc["meshes"][node["mesh"]]["primitives"][0]["attributes"][name]


def _float_view(doc: dict, binary: bytearray, index: int) -> tuple[int, int, np.ndarray]:
    acc = doc["accessors"][index]
    assert (
        acc["componentType"] == 5126 and "byteStride" not in doc["bufferViews"][acc["bufferView"]]
    )
    width = {"SCALAR": 1, "VEC3": 3}[acc["type"]]
    start = doc["bufferViews"][acc["bufferView"]]["byteOffset"] + acc.get("byteOffset", 0)
    n = acc["count"] * width
    a = np.frombuffer(bytes(binary[start : start + 4 * n]), np.float32).reshape(-1, width)
    return start, n, a.copy()


def edit(doc: dict, binary: bytearray, index: int, fn) -> None:
    """Replace float accessor ``index``'s data by ``fn(array)``; min and max follow."""
    start, n, a = _float_view(doc, binary, index)
    a = np.ascontiguousarray(fn(a), dtype=np.float32)
    assert a.size == n
    binary[start : start + 4 * n] = a.tobytes()
    acc = doc["accessors"][index]
    if "min" in acc:
        acc["min"] = [float(x) for x in a.min(axis=0)]
        acc["max"] = [float(x) for x in a.max(axis=0)]


def findings(folder: Path) -> dict[tuple[str, str], list[str]]:
    """`planetbake check --json`'s findings, (check, file) -> "element: message"; the
    CLI exits 1 on them."""
    result = run_cli("check", str(folder), "--json")
    assert result.exit_code == 1, result.output
    out: dict[tuple[str, str], list[str]] = {}
    for f in json.loads(result.output)["findings"]:
        out.setdefault((f["check"], f["file"]), []).append(f"{f['element']}: {f['message']}")
    return out


def _fails(folder: Path, check: str, file: str, needle: str) -> list[str]:
    """The findings of ``check`` on ``file``, one of which holds ``needle``."""
    messages = findings(folder).get((check, file), [])
    assert any(needle in m for m in messages), messages
    return messages


def test_a_clean_bake_with_climate_erosion_and_rivers_passes(wet: Path) -> None:
    result = run_cli("check", str(wet), "--json")
    report = json.loads(result.output)
    assert result.exit_code == 0 and report["ok"], result.output
    runs = {(r["check"], r["file"]) for r in report["runs"]}
    assert {
        ("water", "planet.glb"),
        ("biomes", "planet.glb"),
        ("usd.water", "planet.usdc"),
        ("usd.water", "assets/planet_planet.usdc"),
    } <= runs
    doc, binary = read_glb((wet / "planet.glb").read_bytes())
    _, _, flow = _float_view(doc, bytearray(binary), _node_attr(doc, "river", "_FLOW"))
    assert (flow == 0).sum() >= 2 * 10 and flow.max() > 0.05  # mouths, and long rivers
    manifest = json.loads((wet / "manifest.json").read_text())
    assert manifest["rivers"]["count"] > 10 and manifest["lakes"]["count"] > 5


def test_without_an_ocean_rivers_still_end_at_the_sea_level(tmp_path: Path) -> None:
    # The ocean off: no ocean mesh tells USD's check the sea level, the recorded preset
    # does (as glTF's); before, every river of planet.usdc "ended on dry land".
    preset = tmp_path / "dry.yaml"
    preset.write_text(json.dumps({**WET, "name": "dry", "ocean": {"enabled": False}}))
    result = run_cli("build", str(preset), "-o", str(tmp_path), "-q", "--format", "glb",
                     "--format", "usdc")  # fmt: skip
    assert result.exit_code == 0, result.output
    folder = tmp_path / "dry"
    report = json.loads(run_cli("check", str(folder), "--json").output)
    assert report["ok"], report["findings"]
    runs = {(r["check"], r["file"]) for r in report["runs"]}
    assert {("water", "planet.glb"), ("usd.water", "planet.usdc")} <= runs
    assert json.loads((folder / "manifest.json").read_text())["rivers"]["count"] > 10


def test_a_river_that_rises(wet: Path, tmp_path: Path) -> None:
    folder = copy(wet, tmp_path)

    def lift_upstream(doc, binary):
        _, _, flow = _float_view(doc, binary, _node_attr(doc, "river", "_FLOW"))
        far = (flow[:, 0] > 0.02)[:, None]  # corners down from 0.02 lifted: a step up there

        edit(
            doc, binary, _node_attr(doc, "river", "POSITION"), lambda p: np.where(far, p, p * 1.02)
        )

    tamper_glb(folder, "planet.glb", lift_upstream)
    (message,) = _fails(folder, "water", "planet.glb", "segments rise along the flow")
    assert "expected the water never to rise by more than" in message


def test_a_river_that_ends_on_dry_land(wet: Path, tmp_path: Path) -> None:
    folder = copy(wet, tmp_path)

    def turn(doc, binary):  # a quarter turn about the pole: the same rivers, moved inland
        edit(
            doc,
            binary,
            _node_attr(doc, "river", "POSITION"),
            lambda p: np.stack([p[:, 2], p[:, 1], -p[:, 0]], axis=1),
        )

    tamper_glb(folder, "planet.glb", turn)
    messages = _fails(folder, "water", "planet.glb", "rivers end on dry land")
    assert any("expected every river to end in the sea or a lake" in m for m in messages)


def test_a_river_cut_short_of_its_mouth(wet: Path, tmp_path: Path) -> None:
    folder = copy(wet, tmp_path)

    def shift(doc, binary):  # no corner at distance 0: every river stops before its mouth
        edit(doc, binary, _node_attr(doc, "river", "_FLOW"), lambda f: f + 0.5)

    tamper_glb(folder, "planet.glb", shift)
    _fails(folder, "water", "planet.glb", "rivers stop short of their mouth")


def test_a_river_without_its_flow(wet: Path, tmp_path: Path) -> None:
    folder = copy(wet, tmp_path)

    def drop(doc, binary):
        node = next(n for n in doc["nodes"] if (n.get("extras") or {}).get("role") == "river")
        del doc["meshes"][node["mesh"]]["primitives"][0]["attributes"]["_FLOW"]

    tamper_glb(folder, "planet.glb", drop)
    _fails(folder, "water", "planet.glb", "no _FLOW attribute")


def test_a_lake_that_is_not_flat(wet: Path, tmp_path: Path) -> None:
    folder = copy(wet, tmp_path)

    def tilt(doc, binary):
        def fn(p):
            p[0] *= 1.01  # one corner of the first lake face, 1 % higher
            return p

        edit(doc, binary, _node_attr(doc, "lake", "POSITION"), fn)

    tamper_glb(folder, "planet.glb", tilt)
    messages = _fails(folder, "water", "planet.glb", "lakes are not flat")
    assert any("expected one level within" in m for m in messages)


def test_a_lake_face_spanning_the_planet_stops_the_search_not_the_check(
    wet: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # One corner across the planet makes every lake face every ray's candidate; the
    # search's budget (lowered here to what this small bake stays under untampered)
    # turns the quadratic search into one finding instead of hours.
    from planetbake.check import geometry

    monkeypatch.setattr(geometry, "SEARCH_BUDGET", 20_000)
    assert run_cli("check", str(wet)).exit_code == 0
    folder = copy(wet, tmp_path)

    def stretch(doc, binary):
        def fn(p):
            p[0] = -3.0 * p[0]
            return p

        edit(doc, binary, _node_attr(doc, "lake", "POSITION"), fn)

    tamper_glb(folder, "planet.glb", stretch)
    messages = _fails(folder, "water", "planet.glb", "could not be checked: SearchBudgetError")
    assert any("ray-triangle tests for" in m and "over the 20000 allowed" in m for m in messages)


def test_a_lake_that_spills_over_its_basin(wet: Path, tmp_path: Path) -> None:
    folder = copy(wet, tmp_path)

    def flood(doc, binary):  # every lake 2 % of the radius higher: over its rim
        edit(doc, binary, _node_attr(doc, "lake", "POSITION"), lambda p: p * 1.02)

    tamper_glb(folder, "planet.glb", flood)
    messages = _fails(folder, "water", "planet.glb", "spill over their basin")
    assert any(
        "expected the ground at the outline at or above the lake's level" in m for m in messages
    )


def test_a_lake_on_no_lower_ground(wet: Path, tmp_path: Path) -> None:
    folder = copy(wet, tmp_path)

    def drain(doc, binary):  # lakes sunk under their beds hold no water
        edit(doc, binary, _node_attr(doc, "lake", "POSITION"), lambda p: p * 0.9)

    tamper_glb(folder, "planet.glb", drain)
    _fails(folder, "water", "planet.glb", "lakes stand on no lower ground")


def test_a_rock_standing_in_a_lake(wet: Path, tmp_path: Path) -> None:
    folder = copy(wet, tmp_path)

    def wade(doc, binary):
        _, _, lake = _float_view(doc, binary, _node_attr(doc, "lake", "POSITION"))
        middle = lake.reshape(-1, 3, 3)[0].mean(axis=0)
        node = next(i for i, n in enumerate(doc["nodes"]) if n.get("name") == "rocks_rock_0")
        attrs = doc["nodes"][node]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]

        def fn(t):
            t[len(t) // 2] = middle  # not the first: every instance is looked at
            return t

        edit(doc, binary, attrs["TRANSLATION"], fn)

    tamper_glb(folder, "planet.glb", wade)
    messages = _fails(folder, "water", "planet.glb", "instances stand in a river or a lake")
    assert any(m.startswith("/nodes/") and "rocks_rock_0: 1 of" in m for m in messages)


def test_a_biome_value_with_no_name(wet: Path, tmp_path: Path) -> None:
    folder = copy(wet, tmp_path)

    def rename(doc, binary):
        node = next(n for n in doc["nodes"] if n.get("name") == "planet")
        acc = doc["accessors"][doc["meshes"][node["mesh"]]["primitives"][0]["attributes"]["_BIOME"]]
        view = doc["bufferViews"][acc["bufferView"]]
        names.extend(doc["meshes"][node["mesh"]]["extras"]["biomes"])
        # vertex 0's biome one past the names: the first index without one
        binary[view["byteOffset"] + acc.get("byteOffset", 0)] = len(names)

    names: list[str] = []
    tamper_glb(folder, "planet.glb", rename)
    (message,) = _fails(folder, "biomes", "planet.glb", "1 biome values name no biome")
    assert message.startswith("/meshes/0/extras/biomes")
    assert f"the first {len(names)} at element 0" in message


def _tamper_usd(folder: Path, rel: str, fn) -> None:
    from pxr import Sdf

    layer = Sdf.Layer.FindOrOpen(str(folder / rel))
    fn(layer)
    layer.Save()
    rehash(folder, rel)


def test_usd_a_river_that_rises_and_an_unnamed_biome(wet: Path, tmp_path: Path) -> None:
    from pxr import Vt

    folder = copy(wet, tmp_path)

    def lift(layer):
        (spec,) = [
            s for s in _prims(layer) if s.attributes.get("points") and "river" in str(s.path)
        ]
        flow = np.array(spec.attributes["primvars:flow"].default)
        index = np.array(spec.attributes["primvars:flow:indices"].default)
        faces = np.array(spec.attributes["faceVertexIndices"].default)
        points = np.array(spec.attributes["points"].default, np.float32)
        near = np.zeros(len(points), bool)  # every point down the rivers from 0.02: a step up
        near[faces[flow[index] <= 0.02]] = True
        points[near] *= 1.02
        spec.attributes["points"].default = Vt.Vec3fArray.FromNumpy(points)

    def rename(layer):
        spec = next(
            s for s in _prims(layer) if "primvars:biome" in s.attributes and "LOD0" in str(s.path)
        )
        values = np.array(spec.attributes["primvars:biome"].default, np.int32)
        values[3] = 99
        spec.attributes["primvars:biome"].default = Vt.IntArray.FromNumpy(values)

    _tamper_usd(folder, "assets/planet_rivers.usdc", lift)
    _tamper_usd(folder, "assets/planet_planet.usdc", rename)
    found = findings(folder)
    rise = found[("usd.water", "planet.usdc")]
    assert any("segments rise along the flow" in m and "/wet/rivers" in m for m in rise), rise
    named = found[("usd.water", "assets/planet_planet.usdc")]
    assert any(
        "primvars:biome" in m and "name no biome, the first 99 at element 3" in m for m in named
    ), named


def _prims(layer):
    out = []

    def visit(path):
        spec = layer.GetPrimAtPath(path)
        if spec is not None:
            out.append(spec)

    layer.Traverse(layer.pseudoRoot.path, visit)
    return out


@pytest.mark.parametrize("target", ["godot", "unreal", "web"])
def test_targets_lay_water_out_as_the_ocean_and_pass(
    tmp_path: Path, target: str, validate_gltf
) -> None:
    """Rivers and lakes are their own plain nodes (role river, lake), beside the ocean and
    like it: one level, no LOD group, no colliders; in USD their own components; check
    holds their rules on each target's files, and the Khronos validator finds them clean
    (_FLOW included, compressed and quantised for web)."""
    folder = _bake(tmp_path, "--target", target)
    report = check_folder(folder)
    assert report.ok, report.to_text()
    for result in validate_gltf([folder / "planet.glb"]):
        assert result["numErrors"] == 0 and result["numWarnings"] == 0, result["messages"]
    doc, _ = read_glb((folder / "planet.glb").read_bytes())
    by_role = {}
    for i, n in enumerate(doc["nodes"]):
        by_role.setdefault((n.get("extras") or {}).get("role"), []).append((i, n))
    top = set(doc["scenes"][doc.get("scene", 0)]["nodes"])
    for role, name in (("ocean", "ocean"), ("river", "rivers"), ("lake", "lakes")):
        ((index, node),) = by_role[role]
        assert node["name"] == name and index in top and "mesh" in node
        assert not node.get("children") and "lod" not in node["extras"]
        assert not {"MSFT_lod", "EXT_mesh_gpu_instancing"} & set(node.get("extensions", {}))
    colliders = [n["name"] for _, n in by_role.get("collider", [])]
    assert not [c for c in colliders if "river" in c or "lake" in c or "ocean" in c], colliders
    if target == "unreal":
        from pxr import Kind, Usd

        stage = Usd.Stage.Open(str(folder / "planet.usdc"))
        for name in ("ocean", "rivers", "lakes"):
            prim = stage.GetPrimAtPath(f"/wet/{name}")
            assert Usd.ModelAPI(prim).GetKind() == Kind.Tokens.component, name
            assert not prim.GetVariantSets().GetNames()  # one level: no LOD variant set
