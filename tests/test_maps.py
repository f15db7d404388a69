"""Maps out (issue 24 item 1): projections, the writer, validation, the guard, bakes."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from planetbake.formats import MAP_KINDS, PROJECTIONS, map_files
from planetbake.geometry.projection import FACES, cube_dirs, equirect_dirs, face_of
from planetbake.images import encode_png
from planetbake.preset import load_preset
from planetbake.preset.loader import load_preset_text
from planetbake.scene import SurfaceMaps
from planetbake.writers import maps as writer
from tests.helpers import run_cli

# OpenGL's "selection of cube map images" (major axis, sc, tc, ma): the reference the
# writer's directions are held to, written out as the specification's table.
GL_TABLE = {
    "px": lambda r: (-r[:, 2], -r[:, 1], r[:, 0]),
    "nx": lambda r: (r[:, 2], -r[:, 1], r[:, 0]),
    "py": lambda r: (r[:, 0], r[:, 2], r[:, 1]),
    "ny": lambda r: (r[:, 0], -r[:, 2], r[:, 1]),
    "pz": lambda r: (r[:, 0], -r[:, 1], r[:, 2]),
    "nz": lambda r: (-r[:, 0], -r[:, 1], r[:, 2]),
}


def gl_lookup(dirs: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(face index, column, row) OpenGL samples for each direction (n, 3)."""
    face = face_of(dirs)
    col, row = np.empty(len(dirs), np.int64), np.empty(len(dirs), np.int64)
    for f, name in enumerate(FACES):
        sel = face == f
        sc, tc, ma = GL_TABLE[name](dirs[sel])
        s, t = (sc / np.abs(ma) + 1) / 2, (tc / np.abs(ma) + 1) / 2
        col[sel] = np.floor(s * size).astype(np.int64)
        row[sel] = np.floor(t * size).astype(np.int64)
    return face, col, row


@pytest.mark.parametrize("size", [1, 8, 33])
def test_every_cube_pixel_is_where_opengl_samples_its_direction(size: int) -> None:
    for f, name in enumerate(FACES):
        dirs = cube_dirs(name, size, 0, size).reshape(-1, 3)
        assert np.allclose(np.sqrt((dirs * dirs).sum(1)), 1.0)
        face, col, row = gl_lookup(dirs, size)
        j, i = np.divmod(np.arange(size * size), size)
        assert (face == f).all() and (col == i).all() and (row == j).all(), name


def test_an_odd_face_s_middle_pixel_looks_exactly_along_its_axis() -> None:
    axes = {"px": (1, 0, 0), "nx": (-1, 0, 0), "py": (0, 1, 0), "ny": (0, -1, 0)}
    axes |= {"pz": (0, 0, 1), "nz": (0, 0, -1)}
    for name, axis in axes.items():
        assert tuple(cube_dirs(name, 33, 16, 17)[0, 16]) == axis


def test_the_cube_faces_meet_edge_to_edge() -> None:
    # Every border pixel's nearest pixel on another face is about one pixel away.
    n = 16
    dirs = np.stack([cube_dirs(f, n, 0, n) for f in FACES])  # (6, n, n, 3)
    border = np.zeros((n, n), bool)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    spacing = np.arccos(np.clip((dirs[:, :, 1:] * dirs[:, :, :-1]).sum(-1), -1, 1)).max()
    for f in range(6):
        mine = dirs[f][border]
        others = np.concatenate([dirs[g].reshape(-1, 3) for g in range(6) if g != f])
        nearest = np.arccos(np.clip(mine @ others.T, -1, 1)).min(axis=1)
        assert nearest.max() < 1.5 * spacing


def test_equirect_longitude_0_is_the_left_edge_east_runs_right_north_is_up() -> None:
    w, h = 64, 32
    d = equirect_dirs(w, h, 0, h)
    lon = np.mod(np.arctan2(d[..., 0], d[..., 2]), 2 * np.pi)  # atan2(x, z): 0 at +Z
    lat = np.arcsin(d[..., 1])
    assert np.allclose(lon, 2 * np.pi * (np.arange(w) + 0.5)[None, :] / w)
    assert np.allclose(lat, np.pi / 2 - np.pi * (np.arange(h) + 0.5)[:, None] / h)
    assert (d[0, :, 1] > 0.99).all() and (d[-1, :, 1] < -0.99).all()  # north on top
    # +Z (longitude 0) lies between the last and the first column; +X a quarter in.
    assert d[h // 2, 0, 2] > 0.99 and d[h // 2, -1, 2] > 0.99
    assert d[h // 2, w // 4, 0] > 0.99 and d[h // 2, w // 4 - 1, 0] > 0.99
    assert np.array_equal(equirect_dirs(w, h, 5, 9), d[5:9])  # a band is its rows


def synthetic(kinds: tuple[str, ...], projection: str, size: int, wobble: float) -> SurfaceMaps:
    def altitude(u: np.ndarray) -> np.ndarray:
        return 1.0 + wobble * u[:, 1] * u[:, 0]

    def color(alt: np.ndarray) -> np.ndarray:
        return np.column_stack([alt - 0.9, np.full_like(alt, 0.5), 1.1 - alt])

    return SurfaceMaps(kinds, projection, size, altitude, color, 0.9, 1.1)


def decoded(files: dict, name: str) -> np.ndarray:
    with Image.open(io.BytesIO(bytes(files[name]))) as img:
        return np.asarray(img)


@pytest.mark.parametrize("projection", ["equirect", "cube"])
def test_the_writer_samples_its_functions_at_each_pixel_s_direction(projection: str) -> None:
    maps = synthetic(("height", "normal", "color"), projection, 16, 0.05)
    files = writer.write_maps(maps)
    assert sorted(files) == sorted(n for k in maps.kinds for n in map_files(k, projection))
    for f, face in enumerate(PROJECTIONS[projection].faces):
        w, h = writer.image_size(projection, 16)
        dirs = writer.directions(projection, face, 16, 0, h).reshape(-1, 3)
        want = writer.quantise_height(maps.altitude(dirs), 0.9, 1.1).reshape(h, w)
        assert np.array_equal(decoded(files, map_files("height", projection)[f]), want)
        normal = decoded(files, map_files("normal", projection)[f]).reshape(-1, 3) / 127.5 - 1
        assert (normal * dirs).sum(1).min() > 0.9  # outward, near the radial direction
        color = decoded(files, map_files("color", projection)[f])
        assert color.shape == (h, w, 3) and color.dtype == np.uint8


def test_a_sphere_s_normal_map_is_its_directions() -> None:
    maps = synthetic(("normal",), "cube", 64, 0.0)
    files = writer.write_maps(maps)
    for f, face in enumerate(FACES):
        dirs = cube_dirs(face, 64, 0, 64)
        got = decoded(files, map_files("normal", "cube")[f]).astype(int)
        assert np.abs(got - writer.encode_normals(dirs).astype(int)).max() <= 1


def test_the_maps_bytes_do_not_depend_on_the_band(monkeypatch: pytest.MonkeyPatch) -> None:
    maps = synthetic(("height", "normal", "color"), "equirect", 32, 0.05)
    whole = {k: bytes(v) for k, v in writer.write_maps(maps).items()}
    monkeypatch.setattr(writer, "BAND_PIXELS", 40)  # one row and a bit per band
    assert {k: bytes(v) for k, v in writer.write_maps(maps).items()} == whole
    text = Image.open(io.BytesIO(whole["maps/height.png"])).text
    assert text == {"planetbake:min_altitude": "0.9", "planetbake:max_altitude": "1.1"}


@pytest.mark.parametrize(
    ("maps", "needle", "key"),
    [
        ("{kinds: [height, bump]}", "'normal', 'color' or 'biome'", "output.maps.kinds[1]"),
        ("{kinds: [height, biome]}", "a biome map needs a climate", "output.maps.kinds[1]"),
        ("{kinds: [height, height]}", "twice: height", "output.maps.kinds"),
        ("{projection: mercator}", "'equirect' or 'cube'", "output.maps.projection"),
        ("{projection: cube, size: 8192}", "at most 4096 pixels wide", "output.maps.size"),
        ("{size: 16386}", "less than or equal to 16384", "output.maps.size"),
        ("{size: 1025}", "an even number of pixels wide", "output.maps.size"),
        ("{size: 4}", "greater than or equal to 8", "output.maps.size"),
        ("{size: 512.0}", "integer", "output.maps.size"),
        ("{sizes: 512}", "sizes", "output.maps.sizes"),
    ],
)
def test_bad_maps_settings_are_one_line_naming_file_line_and_key(
    tmp_path: Path, maps: str, needle: str, key: str
) -> None:
    preset = tmp_path / "bad.yaml"
    preset.write_text(f"name: bad\noutput:\n  formats: [glb]\n  maps: {maps}\n")
    result = run_cli("build", str(preset), "-o", str(tmp_path / "out"))
    assert result.exit_code == 2
    message = result.stderr.strip()
    assert len(message.splitlines()) == 1, message
    assert f"{preset}:4:" in message and key in message and needle in message, message
    assert not (tmp_path / "out").exists()


def test_maps_are_off_by_default_and_leave_the_canonical_preset_alone() -> None:
    plain = load_preset_text("name: a\n", "a.yaml")
    assert plain.output.maps is None and "maps" not in plain.canonical()["output"]
    on = load_preset_text("name: a\noutput: {maps: {}}\n", "a.yaml")
    assert on.output.maps is not None and on.output.maps.kinds == ("height", "normal", "color")
    assert on.canonical()["output"]["maps"]["projection"] == "equirect"


def test_the_guard_counts_the_largest_maps_and_says_which_key_to_lower(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from planetbake import resources
    from planetbake.errors import ResourceError

    preset = load_preset_text(
        "name: a\nplanet: {lods: [2]}\noutput: {maps: {size: 16384}}\n", "a.yaml"
    )
    stages = resources.estimate_stages(preset)
    raw = 16384 * 8192 * (2 + 3 + 3)  # height 16-bit grey, normal and color RGB8
    assert stages["maps"] == resources.MAPS_BAND_BYTES + raw
    eroded = load_preset_text(
        "name: a\nplanet: {lods: [2]}\nerosion: {}\noutput: {maps: {size: 16384}}\n", "a.yaml"
    )  # its pixels are located on LOD0 too
    extra = resources.estimate_stages(eroded)["maps"] - stages["maps"]
    assert extra == resources.MAPS_MESH_BAND_BYTES
    monkeypatch.setattr(resources, "limits", lambda: [resources.Limit("a small box", 1 << 30)])
    with pytest.raises(ResourceError, match="output.maps.size"):
        resources.check_memory(preset)
    assert sum(k.bit_depth * k.channels for k in MAP_KINDS.values()) == 72  # with biome


# -- bakes -----------------------------------------------------------------------------


def bake_maps(tmp_path: Path, maps: str, lods: str = "[3, 2]") -> tuple[Path, dict]:
    preset = tmp_path / "m.yaml"
    preset.write_text(
        f"name: m\nplanet: {{lods: {lods}}}\noutput:\n  formats: [glb]\n  maps: {maps}\n"
    )
    result = run_cli("build", str(preset), "-o", str(tmp_path / "out"), "-q")
    assert result.exit_code == 0, result.stderr
    folder = tmp_path / "out" / "m"
    return folder, json.loads((folder / "manifest.json").read_text())


def lod0_altitudes(preset_file: Path) -> tuple[np.ndarray, np.ndarray]:
    """(unit vertices, altitudes) of the planet's LOD0, from the bake's own mesh."""
    from planetbake.pipeline import bake

    preset = load_preset(preset_file)
    scene = bake(preset)
    mesh = scene.node("planet").mesh
    corners = np.asarray(mesh.positions, np.float64)
    if mesh.indices is not None:
        corners = corners[np.asarray(mesh.indices).reshape(-1)]
    alt = np.sqrt((corners * corners).sum(1))
    return corners / alt[:, None], alt


@pytest.mark.bake
def test_a_cube_pixel_looking_at_a_lod0_vertex_holds_its_altitude(tmp_path: Path) -> None:
    # Odd faces: each face's middle pixel looks exactly along its axis, where the
    # icosphere (level 1 and up) has a vertex.
    folder, manifest = bake_maps(tmp_path, "{kinds: [height], projection: cube, size: 33}")
    info = manifest["maps"]
    low, high = info["min_altitude"], info["max_altitude"]
    assert info["faces"] == list(FACES) and info["files"] == map_files("height", "cube")
    assert {f["path"] for f in manifest["files"]} >= set(info["files"])
    checked = run_cli("check", str(folder))
    assert checked.exit_code == 0, checked.output  # the maps are files of the manifest
    unit, alt = lod0_altitudes(tmp_path / "m.yaml")
    step = (high - low) / 65535
    for name in FACES:
        axis = cube_dirs(name, 33, 16, 17)[0, 16]
        at = np.abs(unit - axis).max(axis=1) < 1e-6
        assert at.any(), name  # the vertex is there
        with Image.open(folder / "maps" / f"height_{name}.png") as img:
            assert img.mode == "I;16" and img.size == (33, 33)
            assert img.text["planetbake:min_altitude"] == repr(low)
            pixel = int(np.asarray(img)[16, 16])
        # The pixel is the vertex's altitude to the 16-bit step (float32 positions aside).
        assert np.abs(low + pixel * step - alt[at]).max() <= step / 2 + 1e-6 * high


@pytest.mark.bake
def test_equirect_maps_are_the_height_function_at_every_pixel_and_seamless(
    tmp_path: Path,
) -> None:
    from planetbake.pipeline import bake

    folder, manifest = bake_maps(tmp_path, "{size: 256}", lods="[2]")
    assert manifest["maps"]["files"] == ["maps/height.png", "maps/normal.png", "maps/color.png"]
    maps = bake(load_preset(tmp_path / "m.yaml")).maps
    assert maps is not None and maps.mesh is None  # nothing but the height function
    assert maps is not None
    with Image.open(folder / "maps" / "height.png") as img:
        assert img.size == (256, 128) and img.mode == "I;16"
        height = np.asarray(img).astype(np.int64)
    dirs = equirect_dirs(256, 128, 0, 128).reshape(-1, 3)
    want = writer.quantise_height(maps.altitude(dirs), maps.low, maps.high).reshape(128, 256)
    assert np.array_equal(height, want)
    # The function is the mesh's: at LOD0's vertices it gives their altitudes.
    unit, alt = lod0_altitudes(tmp_path / "m.yaml")
    assert np.allclose(maps.altitude(unit / np.sqrt((unit * unit).sum(1))[:, None]), alt, rtol=1e-6)
    # Seamless across the wrap: columns W-1 and 0 differ no more than neighbours do.
    inner = np.abs(np.diff(height, axis=1)).max(axis=0)
    assert np.abs(height[:, 0] - height[:, -1]).max() <= inner.max()
    with Image.open(folder / "maps" / "normal.png") as img:
        normal = np.asarray(img).reshape(-1, 3) / 127.5 - 1
    assert np.allclose(np.sqrt((normal * normal).sum(1)), 1, atol=0.02)
    assert (normal * dirs).sum(1).min() > 0  # outward everywhere
    with Image.open(folder / "maps" / "color.png") as img:
        assert img.mode == "RGB" and img.size == (256, 128)


@pytest.mark.bake
def test_cube_maps_meet_across_every_face_edge(tmp_path: Path) -> None:
    n = 32
    folder, _ = bake_maps(tmp_path, f"{{kinds: [height], projection: cube, size: {n}}}")
    faces = {}
    for name in FACES:
        with Image.open(folder / "maps" / f"height_{name}.png") as img:
            faces[name] = np.asarray(img).astype(np.int64)
    values = np.stack([faces[f] for f in FACES]).reshape(-1)
    dirs = np.stack([cube_dirs(f, n, 0, n) for f in FACES]).reshape(-1, 3)
    inner = max(np.abs(np.diff(faces[f], axis=a)).max() for f in FACES for a in (0, 1))
    # Each border pixel and its nearest pixel on another face: neighbours' difference.
    border = np.zeros((n, n), bool)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    face_index = np.repeat(np.arange(6), n * n)
    mine = np.flatnonzero(np.tile(border.reshape(-1), 6))
    for i in mine:
        other = face_index != face_index[i]
        cand = np.flatnonzero(other)
        j = cand[np.argmax(dirs[cand] @ dirs[i])]
        assert abs(values[i] - values[j]) <= inner, (i, j)


def test_the_colour_map_s_codes_are_linear_to_srgb8_s() -> None:
    from planetbake.color import linear_to_srgb8

    edges = writer.srgb8_edges()
    x = np.concatenate(
        [np.random.default_rng(2).random(200_000), edges, np.nextafter(edges, 0), [0.0, 1.0]]
    )
    x = np.concatenate([x, np.nextafter(edges, 2), [-0.5, 1.5]])
    assert np.array_equal(writer.srgb8(x), linear_to_srgb8(x))


@pytest.mark.bake
def test_making_maps_calls_no_transcendental_of_numpy_or_libm() -> None:
    # test_fmath's tripwire (numpy's and math's functions trapped), around the maps
    # writer of both projections instead of the built-ins' bakes, LOD0's part included
    # (erosion's altitudes, the climate's colours and biomes).
    from tests.test_fmath import run_tripwire

    run_tripwire(
        "from planetbake.preset.loader import load_preset_text\n"
        "from planetbake.pipeline import bake\n"
        "from planetbake.writers.maps import write_maps\n"
        "kinds = '[height, normal, color, biome]'\n"
        "for proj in ('equirect', 'cube'):\n"
        "    p = load_preset_text('planet: {lods: [3]}\\nclimate: {}\\nerosion: {steps: 1}\\n'\n"
        "        'output: {maps: {projection: %s, size: 32, kinds: %s}}' % (proj, kinds), 't.yaml')\n"
        "    maps = bake(p).maps\n"
        "    assert maps.mesh is not None and maps.mesh.delta is not None\n"
        "    assert len(write_maps(maps)) > 1\n"
    )


def test_every_map_kind_has_its_sampler_and_encoding() -> None:
    assert list(writer.SAMPLERS) == list(MAP_KINDS) == list(writer.ENCODING)


def maps_folder(tmp_path: Path, projection: str) -> tuple[Path, dict]:
    maps = synthetic(("height", "normal", "color"), projection, 16, 0.05)
    for name, data in writer.write_maps(maps).items():
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_bytes(bytes(data))
    return tmp_path, {"maps": writer.record(maps)}


@pytest.mark.parametrize("projection", ["equirect", "cube"])
def test_check_holds_the_maps_to_the_manifest(tmp_path: Path, projection: str) -> None:
    from planetbake.check.maps import check_maps

    root, manifest = maps_folder(tmp_path, projection)
    runs = check_maps(root, manifest)
    assert len(runs) == 1 + 3 * len(PROJECTIONS[projection].faces)
    assert not [f for r in runs for f in r.findings]
    assert check_maps(root, {"files": []}) == []  # no maps entry, no maps checks


def test_check_finds_a_wrong_altitude_text_depth_size_or_file_list(tmp_path: Path) -> None:
    from planetbake.check.maps import check_maps

    root, manifest = maps_folder(tmp_path, "equirect")

    def findings(entry: dict) -> list[str]:
        runs = check_maps(root, {"maps": entry})
        return [f"{f.file} {f.element}: {f.message}" for r in runs for f in r.findings]

    entry = manifest["maps"]
    assert findings({**entry, "max_altitude": 1.2}) == [
        "maps/height.png tEXt: planetbake:max_altitude is '1.1', the manifest says 1.2"
    ]
    assert "16 x 8, the manifest says 32 x 16" in findings({**entry, "width": 32, "height": 16})[0]
    assert findings({**entry, "files": entry["files"][:2]})[0].startswith(
        "manifest.json /maps/files"
    )
    (root / "maps" / "height.png").write_bytes(encode_png(np.zeros((8, 16, 3), np.uint8)))
    assert "bit depth and colour type (8, 2), expected (16, 0)" in findings(entry)[0]


def mesh_maps(kinds: tuple[str, ...], level: int = 2) -> SurfaceMaps:
    """synthetic's functions plus a MapMesh on the level-``level`` icosphere: a bump
    added at every vertex, each face's corners coloured by their ids, biomes 0..3."""
    from planetbake.geometry.icosphere import icosphere
    from planetbake.scene import MapMesh

    s = icosphere(level)
    delta = 0.01 * ((np.arange(len(s.vertices)) % 7) - 3.0)
    colors = np.broadcast_to((s.faces % 5)[:, :, None] / 4.0, (*s.faces.shape, 3)).copy()
    biome = (np.arange(len(s.faces)) % 4).astype(np.uint8)
    mesh = MapMesh(level, s.faces, delta, colors, biome, ("a", "b", "c", "d"))
    base = synthetic(kinds, "equirect", 32, 0.05)
    return SurfaceMaps(kinds, "equirect", 32, base.altitude, base.color, 0.85, 1.15, mesh)


def test_with_a_map_mesh_a_pixel_takes_its_face_s_corners() -> None:
    """At a vertex's direction the height is the function plus that vertex's delta; at a
    face's centre the colour is its corners' mean and the biome its face's."""
    from planetbake.geometry.icosphere import icosphere

    maps = mesh_maps(("height", "color", "biome"))
    mesh = maps.mesh
    assert mesh is not None and mesh.delta is not None and mesh.colors is not None
    unit = icosphere(mesh.level).vertices
    got = writer.sample(maps, unit[None], 0)
    want = writer.quantise_height(maps.altitude(unit) + mesh.delta, maps.low, maps.high)
    assert np.abs(got["height"][0].astype(int) - want.astype(int)).max() <= 1
    centres = unit[mesh.faces].sum(axis=1)
    centres /= np.sqrt((centres * centres).sum(axis=1))[:, None]
    got = writer.sample(maps, centres[None], 0)
    assert np.array_equal(got["biome"][0], mesh.biome)
    assert np.abs(got["color"][0].astype(int) - writer.srgb8(mesh.colors.mean(axis=1))).max() <= 1


def test_check_finds_a_biome_index_without_a_name(tmp_path: Path) -> None:
    from planetbake.check.maps import check_maps

    maps = mesh_maps(("height", "biome"))
    for name, data in writer.write_maps(maps).items():
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_bytes(bytes(data))
    entry = writer.record(maps)
    assert entry["biomes"] == ["a", "b", "c", "d"]

    def findings(entry: dict) -> list[str]:
        runs = check_maps(tmp_path, {"maps": entry})
        return [f"{f.file} {f.element}: {f.message}" for r in runs for f in r.findings]

    assert findings(entry) == []
    assert findings({**entry, "biomes": ["a", "b"]}) == [
        "maps/biome.png IDAT: biome index 3 has no name (2 biomes listed)"
    ]
    assert findings({k: v for k, v in entry.items() if k != "biomes"})[0].startswith(
        "manifest.json /maps/biomes"
    )


@pytest.mark.bake
def test_maps_show_erosion_rivers_and_biomes_at_lod0_vertices(tmp_path: Path) -> None:
    """With a climate, erosion and carved rivers, a pixel at a LOD0 vertex's direction
    holds the bake's altitude there (not the height function's), the biome map holds
    LOD0's face biomes, the manifest names them, and check passes."""
    from planetbake.geometry.icosphere import icosphere
    from planetbake.pipeline import bake

    extra = "climate: {}\nerosion: {steps: 4}\nrivers: {carve: 0.01, threshold: 0.002}\n"
    preset = tmp_path / "m.yaml"
    preset.write_text(
        "name: m\nplanet: {lods: [4, 3]}\n" + extra
        + "output:\n  formats: [glb]\n  maps: {kinds: [height, normal, color, biome], size: 64}\n"
    )  # fmt: skip
    scene = bake(load_preset(preset))
    maps = scene.maps
    assert maps is not None and maps.mesh is not None and maps.mesh.delta is not None
    moved = np.flatnonzero(maps.mesh.delta)
    assert moved.size > 100  # erosion and the beds changed many vertices
    unit, alt = lod0_altitudes(preset)  # the soup's corners: the bake's altitudes
    got = writer.sample(maps, unit[None], 0)["height"][0]
    step = (maps.high - maps.low) / 65535
    assert np.abs(maps.low + got * step - alt).max() <= step / 2 + 1e-6 * maps.high
    plain = maps.altitude(unit)
    assert np.abs(plain - alt).max() > 100 * step  # the height function alone is not it
    assert scene.biomes is not None
    sphere_faces = scene.biomes.faces[4]
    centres = icosphere(4).vertices[maps.mesh.faces].sum(axis=1)
    centres /= np.sqrt((centres * centres).sum(axis=1))[:, None]
    assert np.array_equal(writer.sample(maps, centres[None], 0)["biome"][0], sphere_faces)
    result = run_cli("build", str(preset), "-o", str(tmp_path / "out"), "-q")
    assert result.exit_code == 0, result.stderr
    folder = tmp_path / "out" / "m"
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["maps"]["biomes"] == list(scene.biomes.names)
    with Image.open(folder / "maps" / "biome.png") as img:
        assert img.mode == "L" and int(np.asarray(img).max()) < len(scene.biomes.names)
    checked = run_cli("check", str(folder))
    assert checked.exit_code == 0, checked.output
