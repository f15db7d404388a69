"""The preview renderer on Mesa's llvmpipe: golden images of every built-in preset,
the LOD contact sheet, turntables (APNG and GIF), GPU instances, and life without GL.

Render tests never skip: CI installs EGL and Mesa (make test) and renders for real.
Regenerate the golden images with ``make golden`` (tools/golden.py), never inside a
test run: the tests only compare. On a mismatch the actual, expected and diff images go to ``$PLANETBAKE_ARTIFACTS``
(default: pytest's temporary folder), named in the failure message.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import zlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from planetbake.gltf import draws
from planetbake.images import PNG_MAGIC, encode_png
from planetbake.preset import builtin_names
from planetbake.preview import (
    PreviewOptions,
    Renderer,
    load_scene,
    preview_bytes,
    render_lod_sheet,
    render_still,
    render_turntable,
)
from planetbake.preview.anim import encode_gif, gif_frames, lzw_encode, png_frames
from planetbake.preview.font import GLYPH_H, draw_text, text_mask
from planetbake.writers import write
from tests.helpers import ROOT, run_cli
from tests.test_check import instanced_scene

# Bakes through the CLI or in fresh processes, seconds each: the bake stage (pytest -m bake).
pytestmark = pytest.mark.bake

PRESETS = ["default", *builtin_names()]
GOLDEN = Path(__file__).parent / "golden"
SIZE = 160
# A pixel differs when a channel moves by more than this; the image fails when more
# than BAD_FRACTION of its pixels differ or the mean difference exceeds MEAN_LIMIT.
PIXEL_TOLERANCE, BAD_FRACTION, MEAN_LIMIT = 24, 0.005, 1.0


# --- decoding what the encoders wrote (independently of them) ----------------------


def png_chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    assert data[:8] == PNG_MAGIC
    out, offset = [], 8
    while offset < len(data):
        length, tag = struct.unpack_from(">I4s", data, offset)
        payload = data[offset + 8 : offset + 8 + length]
        (crc,) = struct.unpack_from(">I", data, offset + 8 + length)
        assert crc == zlib.crc32(tag + payload) & 0xFFFFFFFF, tag
        out.append((tag, payload))
        offset += 12 + length
    return out


def unfilter(raw: bytes, w: int, h: int, c: int) -> np.ndarray:
    """Rows of filter type 0 (the only one planetbake writes) to an (h, w, c) image."""
    rows = np.frombuffer(raw, np.uint8).reshape(h, 1 + w * c)
    assert not rows[:, 0].any(), "only PNG filter type 0 is expected"
    return rows[:, 1:].reshape(h, w, c)


def read_png(data: bytes) -> np.ndarray:
    chunks = png_chunks(data)
    w, h, depth, color = struct.unpack(">IIBB", chunks[0][1][:10])
    assert depth == 8
    idat = b"".join(p for t, p in chunks if t == b"IDAT")
    return unfilter(zlib.decompress(idat), w, h, {2: 3, 6: 4}[color])


def apng_frames(data: bytes) -> list[np.ndarray]:
    """Every frame of an APNG, checking acTL and the fcTL / fdAT sequence numbers."""
    chunks = png_chunks(data)
    w, h, _, color = struct.unpack(">IIBB", chunks[0][1][:10])
    c = {2: 3, 6: 4}[color]
    (count, _) = struct.unpack(">II", next(p for t, p in chunks if t == b"acTL"))
    frames, seq = [], 0
    for tag, payload in chunks:
        if tag == b"fcTL":
            assert struct.unpack_from(">I", payload)[0] == seq
            seq += 1
        elif tag == b"IDAT":
            frames.append(unfilter(zlib.decompress(payload), w, h, c))
        elif tag == b"fdAT":
            assert struct.unpack_from(">I", payload)[0] == seq
            seq += 1
            frames.append(unfilter(zlib.decompress(payload[4:]), w, h, c))
    assert len(frames) == count
    return frames


def lzw_decode(data: bytes, min_size: int) -> bytes:
    """GIF LZW, as decoders read it (the table grows one entry per code after the first)."""
    clear, end = 1 << min_size, (1 << min_size) + 1
    bits = int.from_bytes(data, "little")
    pos, width = 0, min_size + 1
    table: list[bytes] = [bytes([i]) for i in range(clear)] + [b"", b""]
    out, prev = bytearray(), None
    while True:
        code = (bits >> pos) & ((1 << width) - 1)
        pos += width
        if code == clear:
            table, width, prev = table[: end + 1], min_size + 1, None
            continue
        if code == end:
            return bytes(out)
        if prev is None:
            entry = table[code]
        else:
            entry = table[code] if code < len(table) else prev + prev[:1]
            table.append(prev + entry[:1])
        out += entry
        if len(table) == (1 << width) and width < 12:
            width += 1
        prev = entry


def gif_first_frame(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """(palette (256, 3), indices (h, w)) of a GIF's first image."""
    w, h, flags = struct.unpack_from("<HHB", data, 6)
    palette = np.frombuffer(data[13 : 13 + 768], np.uint8).reshape(256, 3)
    offset = 13 + 768
    while data[offset] == 0x21:  # extensions
        offset += 2
        while data[offset]:
            offset += data[offset] + 1
        offset += 1
    assert data[offset] == 0x2C
    offset += 10
    min_size = data[offset]
    offset += 1
    payload = bytearray()
    while data[offset]:
        payload += data[offset + 1 : offset + 1 + data[offset]]
        offset += data[offset] + 1
    indices = np.frombuffer(lzw_decode(bytes(payload), min_size), np.uint8)
    return palette, indices[: w * h].reshape(h, w)


# --- fixtures ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> dict[str, Path]:
    """Every preset baked at level 4 as glb only (fast; the preview reads planet.glb)."""
    root = tmp_path_factory.mktemp("preview")
    out = {}
    for name in PRESETS:
        args = [] if name == "default" else ["--preset", name]
        result = run_cli("build", *args, "--lod", "4", "--format", "glb", "-o", str(root), "-q")
        assert result.exit_code == 0, result.output
        out[name] = root / name
    return out


@pytest.fixture(scope="module")
def renderer():
    with Renderer() as r:  # no skip: without EGL this fails, as it must in CI
        yield r


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory) -> Path:
    folder = Path(os.environ.get("PLANETBAKE_ARTIFACTS") or tmp_path_factory.getbasetemp())
    return folder / "golden-diff"


def compare_golden(name: str, actual: np.ndarray, artifacts: Path) -> None:
    path = GOLDEN / f"{name}.png"
    assert path.is_file(), f"{path} is missing: run make golden"
    expected = read_png(path.read_bytes())
    assert actual.shape == expected.shape, (actual.shape, expected.shape)
    diff = np.abs(actual.astype(np.int16) - expected.astype(np.int16))
    bad = diff.max(axis=-1) > PIXEL_TOLERANCE
    fraction, mean = float(bad.mean()), float(diff.mean())
    if fraction > BAD_FRACTION or mean > MEAN_LIMIT:
        artifacts.mkdir(parents=True, exist_ok=True)
        shown = (expected // 3).astype(np.uint8)
        shown[bad] = (255, 0, 255)
        for suffix, img in (("actual", actual), ("expected", expected), ("diff", shown)):
            (artifacts / f"{name}-{suffix}.png").write_bytes(encode_png(img))
        pytest.fail(
            f"{name}: {fraction:.2%} of pixels differ by more than {PIXEL_TOLERANCE}/255 "
            f"(mean difference {mean:.2f}); see {artifacts}/{name}-{{actual,expected,diff}}.png"
        )


# --- golden images ----------------------------------------------------------------


@pytest.mark.parametrize("name", PRESETS)
def test_golden_preview(small, renderer, artifacts, name: str) -> None:
    img = render_still(load_scene(small[name]), PreviewOptions(width=SIZE, height=SIZE), renderer)
    assert img.shape == (SIZE, SIZE, 3) and img.dtype == np.uint8
    # The planet fills the middle; the corners are the background.
    assert (
        img[SIZE // 2 - 10 : SIZE // 2 + 10, SIZE // 2 - 10 : SIZE // 2 + 10] != [8, 9, 16]
    ).any()
    assert (img[:4, :4] == [8, 9, 16]).all()
    compare_golden(name, img, artifacts)


def test_cli_preview_matches_golden(small, artifacts, tmp_path: Path) -> None:
    out = tmp_path / "still.png"
    result = run_cli("preview", str(small["volcanic"]), "-o", str(out), "--size", str(SIZE))
    assert result.exit_code == 0, result.output
    assert result.output.strip() == f"wrote {out}"
    compare_golden("volcanic", read_png(out.read_bytes()), artifacts)


def test_renders_are_repeatable(small, renderer) -> None:
    gf = load_scene(small["earthlike"])
    options = PreviewOptions(width=96, height=64)
    a, b = (render_still(gf, options, renderer) for _ in range(2))
    assert a.shape == (64, 96, 3) and np.array_equal(a, b)


# --- contact sheet, turntable -----------------------------------------------------


@pytest.mark.parametrize("cell", [160, 100])
def test_lod_sheet_has_every_lod_labelled_with_its_faces(small, renderer, cell: int) -> None:
    folder = small["earthlike"]
    lods = json.loads((folder / "manifest.json").read_text())["lods"]
    sheet = render_lod_sheet(load_scene(folder), PreviewOptions(width=cell, height=cell), renderer)
    # Scale 1 below 200 pixels, 3 pixels of padding; two lines where one does not fit.
    lines = 1 if cell == 160 else 2
    strip = lines * GLYPH_H + (lines - 1) * 2 + 6
    cols = min(len(lods), 4)
    rows = -(-len(lods) // cols)
    assert sheet.shape == (rows * (cell + strip), cols * cell, 3)
    for i, lod in enumerate(lods):
        texts = (
            [f"LOD{i}  {lod['faces']:,} FACES"]
            if lines == 1
            else [f"LOD{i}", f"{lod['faces']:,} FACES"]
        )
        for k, label in enumerate(texts):
            mask = text_mask(label)
            y = (i // cols) * (cell + strip) + cell + 3 + k * (GLYPH_H + 2)
            x = (i % cols) * cell + (cell - mask.shape[1]) // 2
            region = sheet[y : y + mask.shape[0], x : x + mask.shape[1]]
            assert np.array_equal((region == 235).all(axis=-1), mask), label
    # Coarser levels are different pictures of the same planet.
    first, last = sheet[:cell, :cell], sheet[:cell, (cols - 1) * cell : cols * cell]
    assert not np.array_equal(first, last)


def test_turntable_apng(small, tmp_path: Path) -> None:
    options = PreviewOptions(width=64, height=48, frames=6, fps=10)
    data = preview_bytes(small["ice"], "spin.png", options, mode="turntable")
    assert png_frames(data) == (64, 48, 6)
    frames = apng_frames(data)
    assert len(frames) == 6 and all(f.shape == (48, 64, 3) for f in frames)
    assert all(not np.array_equal(frames[0], f) for f in frames[1:])
    fctl = [p for t, p in png_chunks(data) if t == b"fcTL"]
    assert {struct.unpack_from(">HH", p, 20) for p in fctl} == {(1, 10)}  # 1/10 s a frame
    assert preview_bytes(small["ice"], "spin.png", options, mode="turntable") == data
    # Through the CLI, into the folder by default.
    result = run_cli("preview", str(small["ice"]), "--turntable", "--frames", "3", "--size", "32")
    assert result.exit_code == 0, result.output
    assert png_frames((small["ice"] / "preview_turntable.png").read_bytes()) == (32, 32, 3)


def test_turntable_gif(small, renderer, tmp_path: Path) -> None:
    out = tmp_path / "spin.gif"
    result = run_cli(
        "preview",
        str(small["desert"]),
        "--turntable",
        "--frames",
        "4",
        "--size",
        "48",
        "-o",
        str(out),
    )
    assert result.exit_code == 0, result.output
    data = out.read_bytes()
    assert gif_frames(data) == (48, 48, 4)
    palette, indices = gif_first_frame(data)
    options = PreviewOptions(width=48, height=48, frames=4)
    frame0 = render_turntable(load_scene(small["desert"]), options, renderer)[0]
    decoded = palette[indices].astype(np.int16)
    assert np.abs(decoded - frame0).mean() < 4.0  # 256 colours of a 48 x 48 planet


def test_gif_lzw_round_trip() -> None:
    rng = np.random.default_rng(5)
    for data in (
        rng.integers(0, 256, 20000, dtype=np.uint8).tobytes(),
        bytes(rng.integers(0, 3, 30000, dtype=np.uint8)),
        b"\7" * 9000,
        b"\1",
    ):
        assert lzw_decode(lzw_encode(data, 8), 8) == data
    frames = [rng.integers(0, 4, (5, 7, 3), dtype=np.uint8) * 60 for _ in range(2)]
    assert gif_frames(encode_gif(frames)) == (7, 5, 2)


# --- instances, options -----------------------------------------------------------


def test_gpu_instances_look_like_plain_nodes(renderer, tmp_path: Path) -> None:
    scene, _ = instanced_scene()
    images = {}
    for mode in ("gpu", "nodes", "none"):
        s = scene.with_target(instancing="nodes" if mode == "nodes" else "gpu")
        if mode == "none":
            s = replace(s, instancers=())
        (tmp_path / f"{mode}.glb").write_bytes(write("glb", s, "planet")["planet.glb"])
        gf = load_scene(tmp_path / f"{mode}.glb")
        if mode == "gpu":
            instanced = [d for d in draws(gf) if d.instances is not None]
            assert sorted(d.instances.count for d in instanced) == [12, 40]
        images[mode] = render_still(gf, PreviewOptions(width=SIZE, height=SIZE, yaw=60), renderer)
    gpu, nodes, none = (images[k].astype(np.int16) for k in ("gpu", "nodes", "none"))
    assert np.abs(gpu - nodes).max(axis=-1).mean() < 0.5
    assert (np.abs(gpu - none).max(axis=-1) > 40).sum() > 50  # rocks and clouds are drawn


def test_options_change_the_picture(small, renderer) -> None:
    gf = load_scene(small["default"])
    base = PreviewOptions(width=80, height=80)
    still = render_still(gf, base, renderer)
    far = render_still(gf, replace(base, distance=20.0), renderer)
    turned = render_still(gf, replace(base, yaw=150.0), renderer)
    clear = render_still(gf, replace(base, background=(0, 0, 0, 0)), renderer)
    lit = render_still(gf, replace(base, light=(0.0, 0.0, -1.0)), renderer)  # from behind

    def covered(img):
        return int((img[..., :3] != still[0, 0]).any(axis=-1).sum())

    assert covered(far) < covered(still) / 4
    assert not np.array_equal(still, turned)
    assert clear.shape == (80, 80, 4) and clear[0, 0, 3] == 0 and clear[40, 40, 3] == 255
    assert lit[20:60, 20:60].mean() < still[20:60, 20:60].mean() / 2


def test_font_masks() -> None:
    assert text_mask("LOD0").shape == (7, 4 * 5 + 3)
    assert text_mask("A", scale=2).shape == (14, 10)
    assert not text_mask("\u00e9").any() and text_mask("a").sum() == text_mask("A").sum()
    img = draw_text(np.zeros((5, 5, 3), np.uint8), "8", -2, -2, (255, 0, 0))
    assert img[..., 0].any() and not img[..., 1].any()


# --- without GL, and without moderngl ---------------------------------------------


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, **env},
        check=False,
    )


@pytest.mark.parametrize(
    ("prelude", "env", "expected"),
    [
        ("", {"GLCONTEXT_LINUX_LIBEGL": "/nonexistent/libEGL.so.1"},
         "preview needs OpenGL 3.3 through EGL, which this machine lacks (/nonexistent/libEGL"
         ".so.1 not loaded); install it with: apt-get install libegl1 libegl-mesa0 libgl1 "
         "libgl1-mesa-dri"),
        ("import sys; sys.modules['moderngl'] = None; ", {},
         "preview needs the Python package moderngl"),
    ],
    ids=["no-egl", "no-moderngl"],
)  # fmt: skip
def test_preview_without_gl_says_how_to_install_it(small, tmp_path, prelude, env, expected):
    code = prelude + "from planetbake.cli import main; main()"
    out = tmp_path / "never.png"
    proc = subprocess.run(
        [sys.executable, "-c", code, "preview", str(small["default"]), "-o", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
        env={**os.environ, **env},
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith(f"planetbake: error: {expected}")
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["nowhere"], "nowhere: no such file or folder"),
        (["{folder}", "--size", "8"], "--size: '8' is not W or WxH with sides of 16..4096"),
        (["{folder}", "--lods", "--turntable"], "--lods and --turntable: choose one"),
        (["{folder}", "-o", "x.gif"], "x.gif: .gif is for --turntable"),
        (["{folder}", "-o", "x.jpg"], "x.jpg: the preview is written as .png"),
        (["{folder}", "--background", "red"], "--background: 'red' is not #rrggbb"),
        (["{folder}", "--light", "1,2"], "--light: '1,2' is not X,Y,Z"),
    ],
)
def test_preview_bad_input(small, tmp_path: Path, args: list[str], message: str) -> None:
    args = [a.format(folder=small["ice"]) for a in args]
    result = run_cli("preview", *args)
    assert result.exit_code == 2
    assert result.output.startswith("planetbake: error: ") and message in result.output


def test_golden_images_are_never_rewritten_by_a_test_run(tmp_path, monkeypatch) -> None:
    # The old switch must not turn a comparison into a rewrite: a wrong picture fails.
    monkeypatch.setenv("PLANETBAKE_REGEN_GOLDEN", "1")
    before = (GOLDEN / "ice.png").read_bytes()
    blank = np.zeros((SIZE, SIZE, 3), np.uint8)
    with pytest.raises(pytest.fail.Exception, match="of pixels differ"):
        compare_golden("ice", blank, tmp_path)
    assert (GOLDEN / "ice.png").read_bytes() == before


@pytest.mark.parametrize(
    "args",
    [["--yaw", "nan"], ["--yaw", "inf"], ["--yaw", "-inf"], ["--pitch", "nan"],
     ["--fov", "nan"], ["--distance", "nan"], ["--distance", "inf"], ["--fps", "nan"],
     ["--fps", "inf"], ["--yaw", "1e400"]],
)  # fmt: skip
def test_preview_options_must_be_finite(small, tmp_path: Path, args: list[str]) -> None:
    out = tmp_path / "x.png"
    result = run_cli("preview", str(small["ice"]), "-o", str(out), "--turntable", *args)
    assert result.exit_code == 2, result.output
    assert f"Invalid value for '{args[0]}'" in result.output
    assert len(result.output.strip().splitlines()) == 1, result.output
    assert "Traceback" not in result.output and not out.exists()


@pytest.mark.parametrize(
    "field", ["yaw", "pitch", "fov", "distance", "fps", "width", "frames", "samples"]
)
def test_preview_options_refuse_non_finite_values(field: str) -> None:
    from planetbake.errors import InputError

    for bad in (float("nan"), float("inf"), -1e12):
        with pytest.raises(InputError, match=f"--{field}: "):
            PreviewOptions(**{field: bad})


def test_other_commands_never_import_moderngl(tmp_path: Path) -> None:
    code = f"""
import sys
from click.testing import CliRunner
import planetbake.cli as cli
run = CliRunner().invoke
for args in (["build", "--preset", "ice", "--lod", "2", "-o", {str(tmp_path)!r}, "-q"],
             ["check", {str(tmp_path / "ice")!r}, "-q"], ["presets"], ["schema"], ["--help"]):
    result = run(cli.main, args)
    assert result.exit_code == 0, (args, result.output)
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("moderngl", "glcontext"))
assert not loaded, loaded
print("ok")
"""
    proc = _python(code)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr


def test_build_with_preview(tmp_path: Path) -> None:
    result = run_cli(
        "build",
        "--preset",
        "archipelago",
        "--lod",
        "3",
        "--format",
        "glb",
        "-o",
        str(tmp_path),
        "--preview",
        "--json",
    )
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    folder = tmp_path / "archipelago"
    assert report["preview"] == str(folder / "preview.png")
    assert read_png((folder / "preview.png").read_bytes()).shape == (512, 512, 3)
    listed = [f["path"] for f in json.loads((folder / "manifest.json").read_text())["files"]]
    assert "preview.png" not in listed
    assert run_cli("check", str(folder), "-q").exit_code == 0


def test_rivers_and_lakes_are_drawn_where_they_are(renderer, tmp_path: Path) -> None:
    """A planet with rivers and lakes (a test preset: no built-in has rivers): the water's
    draws change the picture exactly where their triangles project, in the ocean's blue."""
    from planetbake.preview import _draws, _views
    from planetbake.scene import Role
    from tests.test_rivers import SPEC

    preset = tmp_path / "wet.yaml"
    off = {"enabled": False}  # nothing between the camera and the ground
    preset.write_text(json.dumps({"name": "wet", **SPEC, "clouds": off, "ring": off}))
    result = run_cli("build", str(preset), "--format", "glb", "-o", str(tmp_path), "-q")
    assert result.exit_code == 0, result.output
    gf = load_scene(tmp_path / "wet")
    options = PreviewOptions(width=SIZE, height=SIZE, yaw=270, pitch=20)  # a lake district
    ds = _draws(gf, 0)
    water = [d for d in ds if d.role in (Role.RIVER, Role.LAKE)]
    assert {d.name for d in water} == {"rivers", "lakes"}
    views = _views(ds, options, [options.yaw])
    (wet,) = renderer.render(ds, views, options.style())
    (dry,) = renderer.render([d for d in ds if d not in water], views, options.style())
    assert np.array_equal(render_still(gf, options, renderer), wet[..., :3])  # what preview draws
    changed = np.abs(wet[..., :3].astype(np.int16) - dry[..., :3]).max(axis=-1) > 24
    # Where the water's corners and centres project: those facing the camera, and those
    # above the ground (a lake's shore faces reach under the banks) to be seen.
    from planetbake.check import geometry as geo

    tri = np.concatenate([d.triangles().astype(np.float64) for d in water])
    points = np.concatenate([tri.reshape(-1, 3), tri.mean(axis=1)])
    planet = next(d for d in ds if d.role == Role.PLANET)
    above = geo.radii(points) > geo.ground_radius(planet.triangles(), points)
    to_eye = views[0].eye - points
    cosine = (points * to_eye).sum(axis=1) / (geo.radii(points) * geo.radii(to_eye))
    facing = cosine > 0.3
    seen = above[facing]
    clip = np.c_[points[facing], np.ones(int(facing.sum()))] @ views[0].view_proj.T
    ndc = clip[:, :2] / clip[:, 3:]
    px = np.clip(((ndc[:, 0] + 1) / 2 * SIZE).astype(int), 0, SIZE - 1)
    py = np.clip(((1 - ndc[:, 1]) / 2 * SIZE).astype(int), 0, SIZE - 1)
    near = np.zeros((SIZE, SIZE), bool)
    for dy in range(-3, 4):  # the water's footprint, 3 pixels wide around its points
        for dx in range(-3, 4):
            near[np.clip(py + dy, 0, SIZE - 1), np.clip(px + dx, 0, SIZE - 1)] = True
    assert changed.sum() > 200  # the water is drawn (367 pixels here)
    assert changed[~near].sum() <= 0.02 * changed.sum()  # and only where it is
    # Most of its points above the ground show it (0.72 of 719 here; trees hide the rest).
    assert changed[py, px][seen].mean() > 0.5
    shown = wet[..., :3][changed].astype(np.float64).mean(axis=0)
    assert shown[2] > shown[0] + 20, shown  # the ocean material's blue
