"""Hex tiles (issue 24 items 3 and 4): the Goldberg dual, its conventions and digest,
output.tiles' validation and memory, the files, check (and what it catches in tampered
files), the Khronos validator, usd-core and loaders.gl reading tiles.glb."""

from __future__ import annotations

import hashlib
import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

from planetbake import resources
from planetbake.check import tiles as check_tiles
from planetbake.formats import TILES_MAX_LEVEL, tiles_files
from planetbake.geometry.icosphere import icosphere
from planetbake.geometry.tiles import goldberg, tile_mesh, topology_bytes, topology_digest
from planetbake.preset import load_preset
from tests.helpers import ROOT, run_cli, run_node
from tests.test_check import rehash, write_glb
from tests.test_gltf import read_glb

LOADERS_GL = ROOT / "tests" / "js" / "load_tiles.mjs"


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.sqrt((v * v).sum(axis=1))[:, None]


# --- the tiling ------------------------------------------------------------------------


@pytest.mark.parametrize("level", range(6))
def test_the_dual_has_10_4n_2_tiles_12_of_them_pentagons_ids_0_to_11(level: int) -> None:
    t = goldberg(icosphere(level))
    assert t.count == 10 * 4**level + 2
    assert np.array_equal(np.flatnonzero(t.degrees == 5), np.arange(12))
    assert (t.degrees[12:] == 6).all()
    assert np.array_equal(t.centres, icosphere(level).vertices)  # tile id = vertex id


@pytest.mark.parametrize("level", [0, 2, 4])
def test_rings_run_counter_clockwise_and_neighbour_k_lies_across_edge_k(level: int) -> None:
    t = goldberg(icosphere(level))
    owner, nxt = t.owner, t.following
    a, b = t.corners, t.corners[nxt]
    omega = check_tiles.solid_angles(t.centres[owner], a, b)
    assert (omega > 0).all()  # counter-clockwise seen from outside
    # The great-circle midpoint of edge k is nearer neighbour k's centre than any other.
    mid = unit(a + b)
    near = t.centres[t.neighbours]
    mine = (mid * near).sum(axis=1)
    first, deg = t.offsets[:-1][owner], t.degrees[owner]
    local = np.arange(len(owner)) - first
    for k in range(1, 6):  # every other neighbour of the same tile
        has = k < deg
        other = (first + (local + k) % deg)[has]
        assert (mine[has] > (mid[has] * t.centres[t.neighbours[other]]).sum(axis=1)).all()
    # Neighbour 0 is the smallest, and each neighbour once.
    starts = t.offsets[:-1]
    for k in range(1, 6):
        rows = starts + np.minimum(k, t.degrees - 1)
        assert (t.neighbours[starts] <= t.neighbours[rows]).all()


@pytest.mark.parametrize("level", range(6))
def test_the_areas_cover_the_sphere_once(level: int) -> None:
    t = goldberg(icosphere(level))
    omega = check_tiles.solid_angles(t.centres[t.owner], t.corners, t.corners[t.following])
    assert abs(omega.sum() - 4 * np.pi) < 1e-12 * 4 * np.pi


def test_the_digest_hashes_the_documented_bytes() -> None:
    t = goldberg(icosphere(1))
    data = topology_bytes(t.offsets, t.neighbours)
    want = b"planetbake-tiles-1\n" + struct.pack("<I", 42)
    for i in range(42):
        nbr = t.neighbours[t.offsets[i] : t.offsets[i + 1]]
        want += struct.pack(f"<{1 + len(nbr)}I", len(nbr), *nbr.tolist())
    assert data == want
    assert topology_digest(t.offsets, t.neighbours) == hashlib.sha256(want).hexdigest()
    # check's own copy of the scheme agrees (it reads no writer)
    assert check_tiles.topology_bytes(t.offsets, t.neighbours) == want
    digests = {topology_digest(g.offsets, g.neighbours) for g in map(goldberg, map(icosphere, range(5)))}  # fmt: skip
    assert len(digests) == 5


def test_a_thick_tile_is_a_prism_facing_outwards() -> None:
    t = goldberg(icosphere(2))
    top = np.full(t.count, 1.1)
    p, tri, owner = tile_mesh(t, top, top[t.owner], 0.9)
    assert len(p) == t.count + 2 * len(t.corners) and len(tri) == 3 * len(t.corners)
    assert (owner[tri] == owner[tri[:, :1]]).all()  # every triangle one tile's
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    n = np.cross(b - a, c - a)
    centre = (a + b + c) / 3
    # outward: away from the tile's axis for the walls, away from the centre for the tops
    axis = t.centres[owner[tri[:, 0]]]
    radial = centre - axis * (centre * axis).sum(axis=1)[:, None]
    tops = np.arange(len(tri)) % 3 == 0
    assert ((n[tops] * axis[tops]).sum(axis=1) > 0).all()
    assert ((n[~tops] * radial[~tops]).sum(axis=1) > 0).all()


# --- the preset ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("tiles", "message"),
    [
        ("{level: 8}", "output.tiles.level: Input should be less than or equal to 7"),
        ("{level: 2, style: round}", "output.tiles.style:"),
        ("{level: 2, size: 3}", "output.tiles.size:"),
    ],
)
def test_bad_tiles_are_refused_at_their_line(tmp_path: Path, tiles: str, message: str) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(f"name: t\noutput:\n  tiles: {tiles}\n")
    result = run_cli("build", str(path), "-o", str(tmp_path / "out"))
    assert result.exit_code == 2
    assert f"p.yaml:3: {message}" in result.output


def test_tiles_finer_than_the_climate_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("name: t\nplanet: {lods: [3]}\nclimate: {}\noutput:\n  tiles: {level: 4}\n")
    result = run_cli("build", str(path), "-o", str(tmp_path / "out"))
    assert result.exit_code == 2
    assert "p.yaml:5: output.tiles.level: level 4 is finer than the planet's LOD0" in result.output


def test_off_by_default_and_the_canonical_form_leaves_it_out(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("name: t\n")
    preset = load_preset(path)
    assert preset.output.tiles is None
    assert "tiles" not in preset.canonical()["output"]
    assert "tiles" not in resources.estimate_stages(preset)


def test_the_memory_guard_counts_the_tiles(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(f"name: t\noutput:\n  tiles: {{level: {TILES_MAX_LEVEL}}}\n")
    stages = resources.estimate_stages(load_preset(path))
    assert stages["tiles"] == resources.TILES_BYTES_PER_TILE * (10 * 4**TILES_MAX_LEVEL + 2)


def test_the_usd_formats_add_their_layers() -> None:
    assert tiles_files(["glb"]) == ["tiles.json", "tiles.glb"]
    assert tiles_files(["glb", "usdz", "usda"]) == [
        "tiles.json",
        "tiles.glb",
        "tiles.usda",
        "tiles.usdc",
    ]


# --- bakes -----------------------------------------------------------------------------

# No decorations: the bakes and checks here are about the tiles (a second each).
PRESET = """name: hex
seed: 7
planet: {{lods: [4, 3]}}
vegetation: []
rocks: {{count: 0}}
clouds: {{enabled: false}}
ring: {{enabled: false}}
{climate}output:
  formats: [glb, usdc]
  colliders: false
  tiles: {{level: {level}, style: {style}}}
"""


def bake_tiles(
    tmp_path: Path, style: str = "thick", level: int = 3, climate: bool = True, name: str = "a"
) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(PRESET.format(level=level, style=style, climate="climate: {}\n" if climate else ""))  # fmt: skip
    out = tmp_path / f"out_{name}"
    result = run_cli("build", str(path), "-o", str(out), "-q")
    assert result.exit_code == 0, result.output
    return out / "hex"


@pytest.fixture(scope="module")
def thick(tmp_path_factory) -> Path:
    return bake_tiles(tmp_path_factory.mktemp("thick"))


@pytest.mark.bake
def test_the_files_and_the_manifest(thick: Path) -> None:
    manifest = json.loads((thick / "manifest.json").read_text())
    entry = manifest["tiles"]
    assert entry["files"] == ["tiles.json", "tiles.glb", "tiles.usdc"]
    assert (entry["level"], entry["style"], entry["count"], entry["pentagons"]) == (3, "thick", 642, 12)  # fmt: skip
    doc = json.loads((thick / "tiles.json").read_text())
    assert doc["topology"] == entry["topology"]
    t = goldberg(icosphere(3))
    assert doc["topology"]["digest"] == topology_digest(t.offsets, t.neighbours)
    assert [r["id"] for r in doc["tiles"]] == list(range(642))
    assert {r["biome"] for r in doc["tiles"]} <= set(doc["biomes"])
    assert all(r["biome"] == "ocean" for r in doc["tiles"] if not r["land"])


@pytest.mark.bake
def test_the_same_preset_gives_the_same_bytes(tmp_path: Path, thick: Path) -> None:
    again = bake_tiles(tmp_path, name="again")
    for name in ("tiles.json", "tiles.glb", "tiles.usdc"):
        assert (again / name).read_bytes() == (thick / name).read_bytes(), name


@pytest.mark.bake
def test_check_passes_and_the_validator_finds_nothing(thick: Path, validate_gltf) -> None:
    result = run_cli("check", str(thick))
    assert result.exit_code == 0, result.output
    (report,) = validate_gltf([thick / "tiles.glb"])
    assert report["numErrors"] == 0 and report["numWarnings"] == 0, report["messages"]
    for message in report["messages"]:  # the two Draft extensions, the table's views
        assert message["code"] in {"UNSUPPORTED_EXTENSION", "UNUSED_OBJECT"}, message


@pytest.mark.bake
@pytest.mark.parametrize("style", ["flat", "thick"])
def test_loaders_gl_reads_the_ids_and_the_table_as_tiles_json_has_them(
    tmp_path: Path, style: str
) -> None:
    folder = bake_tiles(tmp_path, style=style, level=2)
    doc = json.loads((folder / "tiles.json").read_text())
    rows = doc["tiles"]
    (report,) = run_node(LOADERS_GL, [folder / "tiles.glb"], what="loaders.gl")
    assert report["ok"], report.get("error")
    (prim,) = report["primitives"]
    (fid,) = prim["featureIds"]
    assert fid["featureCount"] == fid["distinct"] == len(rows) == doc["count"]
    # Every tile's vertices in id order: its centre and corners (and a thick one's base).
    per = [1 + (2 if style == "thick" else 1) * len(r["corners"]) for r in rows]
    assert fid["ids"] == np.repeat(np.arange(len(rows)), per).tolist()
    (table,) = report["propertyTables"]
    assert table["count"] == len(rows)
    props = table["properties"]
    assert {k: v["length"] for k, v in props.items()} == dict.fromkeys(
        ("id", "altitude", "land", "biome"), len(rows)
    )
    assert props["id"]["values"] == list(range(len(rows)))
    assert props["land"]["values"] == [int(r["land"]) for r in rows]
    assert props["biome"]["values"] == [r["biome"] for r in rows]
    want = np.array([r["altitude"] for r in rows], np.float32)
    assert np.array_equal(np.array(props["altitude"]["values"], np.float32), want)


@pytest.mark.bake
def test_the_usd_layer_holds_the_same_ids(thick: Path) -> None:
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(thick / "tiles.usdc"))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Tiles/Mesh"))
    ids = np.array(UsdGeom.PrimvarsAPI(mesh).GetPrimvar("tileId").Get())
    doc, binary = read_glb((thick / "tiles.glb").read_bytes())
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["_FEATURE_ID_0"]]
    view = doc["bufferViews"][acc["bufferView"]]
    glb_ids = np.frombuffer(binary, np.float32, acc["count"], view["byteOffset"])
    assert np.array_equal(ids, glb_ids.astype(np.int64))


# --- tampering -------------------------------------------------------------------------


def tamper_json(folder: Path, fn) -> None:
    doc = json.loads((folder / "tiles.json").read_text())
    fn(doc)
    (folder / "tiles.json").write_text(json.dumps(doc))
    rehash(folder, "tiles.json")


def tamper_glb(folder: Path, fn) -> None:
    doc, binary = read_glb((folder / "tiles.glb").read_bytes())
    binary = bytearray(binary)
    fn(doc, binary)
    (folder / "tiles.glb").write_bytes(write_glb(doc, bytes(binary), align=8))
    rehash(folder, "tiles.glb")


def swap_neighbours(doc: dict) -> None:
    n = doc["tiles"][20]["neighbours"]
    n[0], n[1] = n[1], n[0]


def foreign_neighbour(doc: dict) -> None:
    tile = doc["tiles"][20]
    tile["neighbours"][2] = next(i for i in range(12, 642) if i not in tile["neighbours"] and i != 20)  # fmt: skip


def shrink_tile(doc: dict) -> None:
    # a corner moved: the edge is no longer the neighbour's, and the areas overlap
    doc["tiles"][30]["corners"][0] = doc["tiles"][30]["corners"][1]


def pentagon_moved(doc: dict) -> None:
    """Tiles 0 and 12 swapped everywhere (rows and neighbour ids): twelve pentagons, a
    consistent tiling, but one pentagon not among ids 0..11 as the layout promises."""
    rows = doc["tiles"]
    swap = {0: 12, 12: 0}
    for row in rows:
        row["neighbours"] = [swap.get(n, n) for n in row["neighbours"]]
    rows[0], rows[12] = rows[12], rows[0]
    rows[0]["id"], rows[12]["id"] = 0, 12


def more_features(doc: dict, binary: bytearray) -> None:
    doc["meshes"][0]["primitives"][0]["extensions"]["EXT_mesh_features"]["featureIds"][0]["featureCount"] += 1  # fmt: skip


def fewer_rows(doc: dict, binary: bytearray) -> None:
    doc["extensions"]["EXT_structural_metadata"]["propertyTables"][0]["count"] -= 1


def required(doc: dict, binary: bytearray) -> None:
    doc["extensionsRequired"] = ["EXT_structural_metadata"]


def short_land(doc: dict, binary: bytearray) -> None:
    table = doc["extensions"]["EXT_structural_metadata"]["propertyTables"][0]
    doc["bufferViews"][table["properties"]["land"]["values"]]["byteLength"] -= 1


def boolean_land(doc: dict, binary: bytearray) -> None:
    schema = doc["extensions"]["EXT_structural_metadata"]["schema"]
    schema["classes"]["tile"]["properties"]["land"] = {"type": "BOOLEAN"}


def wrong_ids(doc: dict, binary: bytearray) -> None:
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["_FEATURE_ID_0"]]
    start = doc["bufferViews"][acc["bufferView"]]["byteOffset"]
    binary[start : start + 4] = struct.pack("<f", 5.0)  # tile 0's centre drawn as tile 5


def wrong_altitude(doc: dict, binary: bytearray) -> None:
    table = doc["extensions"]["EXT_structural_metadata"]["propertyTables"][0]
    start = doc["bufferViews"][table["properties"]["altitude"]["values"]]["byteOffset"]
    binary[start + 8 : start + 12] = struct.pack("<f", 7.0)


def bad_enum(doc: dict, binary: bytearray) -> None:
    enum = doc["extensions"]["EXT_structural_metadata"]["schema"]["enums"]["biome"]
    enum["values"][1]["name"] = enum["values"][0]["name"]


def bad_label(doc: dict, binary: bytearray) -> None:
    doc["meshes"][0]["primitives"][0]["extensions"]["EXT_mesh_features"]["featureIds"][0]["label"] = "2 tiles"  # fmt: skip


@pytest.mark.bake
@pytest.mark.parametrize(
    ("file", "fn", "check", "message"),
    [
        ("json", swap_neighbours, "tiles.adjacency", "neighbour k must lie across edge k"),
        ("json", foreign_neighbour, "tiles.adjacency", "the adjacency is not symmetric"),
        ("json", shrink_tile, "tiles.adjacency", "reverse order in both tiles"),
        ("json", pentagon_moved, "tiles.adjacency", "expected exactly ids 0..11"),
        (
            "json",
            lambda d: d["topology"].update(digest="0" * 64),
            "tiles.digest",
            "the neighbours hash to",
        ),  # fmt: skip
        ("json", lambda d: d["tiles"].pop(), "tiles.json", "641 tiles, the manifest says 642"),
        ("glb", more_features, "tiles.gltf", "featureCount: 643, tiles.json has 642 tiles"),
        ("glb", fewer_rows, "tiles.gltf", "2568 bytes; 641 x 1 uint32 need 2564"),
        ("glb", required, "tiles.gltf", "is a Draft extension: never required"),
        ("glb", short_land, "tiles.gltf", "641 bytes; 642 x 1 uint8 need 642"),
        ("glb", boolean_land, "tiles.gltf", "land"),
        ("glb", wrong_ids, "tiles.gltf", "has vertices of different tiles"),
        ("glb", wrong_altitude, "tiles.gltf", "tile 2's altitude is 7.0"),
        ("glb", bad_enum, "tiles.gltf", "names and values must be unique"),
        ("glb", bad_label, "tiles.gltf", "'2 tiles' is not an identifier"),
    ],
)
def test_check_catches_tampered_tiles(
    thick: Path, tmp_path: Path, file: str, fn, check: str, message: str
) -> None:
    folder = tmp_path / "hex"
    shutil.copytree(thick, folder)
    (tamper_json if file == "json" else tamper_glb)(folder, fn)
    result = run_cli("check", str(folder))
    assert result.exit_code == 1, result.output
    rel = "tiles.json" if file == "json" else "tiles.glb"
    lines = [line for line in result.output.splitlines() if line.startswith(f"FAIL {rel}: ")]
    assert any(message in line and line.endswith(f"[{check}]") for line in lines), result.output


@pytest.mark.bake
def test_making_tiles_calls_no_transcendental_of_numpy_or_libm() -> None:
    # test_fmath's tripwire (numpy's and math's functions trapped), around a bake of the
    # tiles (both styles, a climate's biomes) and their writer.
    from tests.test_fmath import run_tripwire

    run_tripwire(
        "from planetbake.preset.loader import load_preset_text\n"
        "from planetbake.pipeline import bake\n"
        "from planetbake.writers import write\n"
        "for style in ('flat', 'thick'):\n"
        "    p = load_preset_text('planet: {lods: [3]}\\nvegetation: []\\nrocks: {count: 0}\\n'\n"
        "        'clouds: {enabled: false}\\nring: {enabled: false}\\nclimate: {}\\n'\n"
        "        'output: {formats: [glb, usdc], colliders: false, tiles: {level: 2, style: %s}}'\n"
        "        % style, 't.yaml')\n"
        "    assert len(write('tiles', bake(p), 'tiles')) == 3\n"
    )


@pytest.mark.bake
def test_with_erosion_and_rivers_a_flat_tile_s_centre_is_on_the_planet(tmp_path: Path) -> None:
    # Tile i's centre is LOD0's vertex i: with the bake's changes to LOD0 (erosion,
    # carved beds, filled lakes) interpolated as the maps take them, it sits on the
    # planet's vertex, not on the height function's surface.
    from planetbake.pipeline import bake

    base = "planet: {lods: [4]}\nvegetation: []\nrocks: {count: 0}\nclouds: {enabled: false}\n"
    base += (
        "ring: {enabled: false}\noutput: {formats: [glb], colliders: false, tiles: {level: 3}}\n"
    )
    (tmp_path / "e.yaml").write_text(base + "erosion: {}\nrivers: {}\n")
    (tmp_path / "n.yaml").write_text(base)
    eroded, plain = (bake(load_preset(tmp_path / f"{n}.yaml")) for n in ("e", "n"))
    t = eroded.tiles
    assert t is not None and plain.tiles is not None
    assert not np.array_equal(t.altitude, plain.tiles.altitude)
    points, _ = eroded.node("planet").mesh.welded
    points = np.asarray(points, np.float64)
    radii = np.sqrt((points * points).sum(axis=1))
    nearest = np.argmax(t.tiling.centres @ (points / radii[:, None]).T, axis=1)
    rows = t.tiling.offsets[:-1] + np.arange(t.tiling.count)  # each tile's centre vertex
    centre = np.asarray(t.positions[rows], np.float64)
    assert np.allclose(np.sqrt((centre * centre).sum(axis=1)), radii[nearest], rtol=0, atol=1e-6)


@pytest.mark.bake
def test_the_asset_validator_finds_nothing_in_the_usd_layer(thick: Path) -> None:
    pytest.importorskip("omni.asset_validator")  # requirements/dev.lock pins it
    import logging

    from omni.asset_validator import ValidationEngine

    logging.getLogger("omni.asset_validator").setLevel(logging.WARNING)
    issues = ValidationEngine(variants=True).validate(str(thick / "tiles.usdc")).issues()
    assert [str(i.message) for i in issues] == []


@pytest.mark.bake
def test_check_refuses_tiles_glb_chunks_padded_to_4_only(thick: Path, tmp_path: Path) -> None:
    folder = tmp_path / "hex"
    shutil.copytree(thick, folder)
    doc, binary = read_glb((folder / "tiles.glb").read_bytes())
    for extra in range(4):  # a JSON chunk 4 bytes off a multiple of 8
        doc["asset"]["extras"]["pad"] = "x" * extra
        data = write_glb(doc, bytes(binary))
        if (20 + struct.unpack_from("<I", data, 12)[0]) % 8:
            break
    (folder / "tiles.glb").write_bytes(data)
    rehash(folder, "tiles.glb")
    result = run_cli("check", str(folder))
    assert result.exit_code == 1
    assert (
        "FAIL tiles.glb: header: the GLB chunks' data do not start at multiples of 8"
        in result.output
    )


@pytest.mark.bake
def test_tiles_glb_is_plain_float_gltf_for_a_compressing_target(tmp_path: Path) -> None:
    # web quantises and compresses its files (and requires both extensions); tiles.glb is
    # game data, plain float for every target, and check holds it to that, not to web.
    path = tmp_path / "w.yaml"
    path.write_text(PRESET.format(level=2, style="flat", climate="").replace("glb, usdc", "glb"))
    result = run_cli("build", str(path), "--target", "web", "-o", str(tmp_path / "out"), "-q")
    assert result.exit_code == 0, result.output
    folder = tmp_path / "out" / "hex"
    doc, _ = read_glb((folder / "tiles.glb").read_bytes())
    assert "extensionsRequired" not in doc
    assert {a["componentType"] for a in doc["accessors"]} == {5126, 5125}  # FLOAT, UINT indices
    planet, _ = read_glb((folder / "planet.glb").read_bytes())
    assert "EXT_meshopt_compression" in planet["extensionsRequired"]
    result = run_cli("check", str(folder))
    assert result.exit_code == 0, result.output
