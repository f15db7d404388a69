"""Every class of bad input: one clear message (file, line, key), exit 2, nothing written."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from planetbake.cli import main

GOOD = """\
seed: 3
planet:
  lods: [3, 2]
terrain:
  max_deformation: 0.1
palette:
  bands:
    - {color: "#112233", weight: 1}
    - {color: "#445566", weight: 2}
"""

CASES = {
    "yaml-syntax": ("seed: 3\nplanet:\n  lods: [3, 2\n", ["syntax error"], 4, None),
    "unknown-key": (
        GOOD.replace("max_deformation", "max_deformaton"),
        ["unknown key 'max_deformaton'", "did you mean 'max_deformation'"],
        5,
        "terrain.max_deformaton",
    ),
    "wrong-type": (GOOD.replace("seed: 3", "seed: three"), ["valid integer"], 1, "seed"),
    "out-of-range": (
        GOOD.replace("max_deformation: 0.1", "max_deformation: 5"),
        ["less than or equal to 0.9"],
        5,
        "terrain.max_deformation",
    ),
    "nan": (
        GOOD.replace("max_deformation: 0.1", "max_deformation: .nan"),
        ["finite number"],
        5,
        "terrain.max_deformation",
    ),
    "infinity": (
        GOOD.replace("max_deformation: 0.1", "max_deformation: .inf"),
        ["finite number"],
        5,
        "terrain.max_deformation",
    ),
    "bad-colour": (
        GOOD.replace("#445566", "#44556"),
        ["colour '#44556'"],
        9,
        "palette.bands[1].color",
    ),
    "empty-palette": (
        "palette:\n  bands: []\n",
        ["at least 1"],
        2,
        "palette.bands",
    ),
    "duplicate-key": (GOOD + "seed: 4\n", ["duplicate key"], 10, "seed"),
    "wrong-lod-order": (
        GOOD.replace("[3, 2]", "[2, 3]"),
        ["strictly decreasing"],
        3,
        "planet.lods",
    ),
    "unknown-kind": (
        "terrain:\n  layers:\n    - kind: ridgd\n",
        ["'fbm', 'hetero', 'ridged', 'terraced' or 'map'"],
        3,
        "terrain.layers[0].kind",
    ),
    "not-a-mapping": ("- 1\n- 2\n", ["must be a mapping"], 1, None),
    "clearance-out-of-range": (
        "clouds: {enabled: false}\nrocks:\n  clearance: -0.1\n",
        ["greater than or equal to 0"],
        3,
        "rocks.clearance",
    ),
    "clusters-too-fine": (
        "vegetation:\n  - kind: bush\n    clusters: 100\n",
        ["less than or equal to 64"],
        3,
        "vegetation[0].clusters",
    ),
    "bad-foliage-colour": (
        "vegetation:\n  - kind: bush\n  - kind: palm\n    foliage: orange\n",
        ["colour 'orange'"],
        4,
        "vegetation[1].foliage",
    ),
    "bad-rock-colour": (
        "rocks:\n  color: [1, 2, 3]\n",
        ["colour"],
        2,
        "rocks.color",
    ),
    "climate-out-of-range": (
        GOOD + "climate:\n  equator: 500\n",
        ["less than or equal to 100"],
        11,
        "climate.equator",
    ),
    "biome-named-rock": (
        GOOD + "climate:\n  biomes:\n    - {name: rock, bands: [{color: '#111111', weight: 1}]}\n",
        ["'rock' is the name of a built-in biome"],
        12,
        "climate.biomes",
    ),
    "biome-range-reversed": (
        GOOD
        + "climate:\n  biomes:\n"
        + "    - name: hot\n      temperature: [30, 10]\n      bands: [{color: '#111111'}]\n",
        ["temperature must satisfy -100 <= low < high <= 100"],
        13,
        "climate.biomes[0].temperature",
    ),
    "unknown-biome": (
        GOOD + "climate: {}\nvegetation:\n  - kind: palm\n    biomes: [desert, jungle]\n",
        ["unknown biome 'jungle'"],
        13,
        "vegetation[0].biomes[1]",
    ),
    "unknown-rock-biome": (
        GOOD + "climate: {}\nrocks:\n  by_biome:\n    desert: {color: '#aa6633'}\n    jungle: {}\n",
        ["unknown biome 'jungle'"],
        14,
        "rocks.by_biome.jungle",
    ),
    "rock-biomes-need-a-climate": (
        GOOD + "rocks:\n  by_biome:\n    desert: {size: 0.01}\n",
        ["by_biome needs a climate"],
        12,
        "rocks.by_biome",
    ),
    "rock-biome-size": (
        GOOD + "climate: {}\nrocks:\n  by_biome:\n    desert: {size: 0}\n",
        ["greater than 0"],
        13,
        "rocks.by_biome.desert.size",
    ),
    "erosion-steps-capped": (
        GOOD + "erosion:\n  steps: 1000\n",
        ["less than or equal to 64"],
        11,
        "erosion.steps",
    ),
    "river-widths": (
        GOOD + "rivers:\n  width: 0.01\n  max_width: 0.005\n",
        ["max_width 0.005 is below width 0.01"],
        11,
        "rivers",
    ),
    "river-material": (
        GOOD + "rivers:\n  material: lava\n",
        ["unknown material 'lava'"],
        11,
        "rivers.material",
    ),
    "biomes-without-climate": (
        GOOD + "rocks:\n  biomes: [desert]\n",
        ["biomes need a climate"],
        11,
        "rocks.biomes",
    ),
}


def _invoke(args: list[str]):
    return CliRunner().invoke(main, args, catch_exceptions=False)


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_preset(tmp_path: Path, case: str) -> None:
    text, needles, line, key = CASES[case]
    preset = tmp_path / "bad.yaml"
    preset.write_text(text)
    out = tmp_path / "out"
    result = _invoke(["build", str(preset), "-o", str(out)])
    assert result.exit_code == 2
    message = result.stderr.strip()
    assert len(message.splitlines()) == 1, message  # one clear message
    assert "Traceback" not in result.output
    assert f"{preset}:{line}:" in message
    if key is not None:
        assert f": {key}: " in message
    for needle in needles:
        assert needle in message
    assert not out.exists()  # nothing written


def test_missing_preset_file(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = _invoke(["build", str(tmp_path / "nope.yaml"), "-o", str(out)])
    assert result.exit_code == 2
    assert "nope.yaml: preset file not found" in result.stderr
    assert not out.exists()


def test_unknown_builtin_suggests(tmp_path: Path) -> None:
    result = _invoke(["build", "--preset", "desrt", "-o", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert "did you mean 'desert'" in result.stderr
    assert not (tmp_path / "out").exists()


def test_output_path_under_a_file(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = _invoke(["build", "--lod", "2", "-o", str(blocker / "sub")])
    assert result.exit_code == 2
    assert "not a folder" in result.stderr
    assert blocker.read_text() == "x"


def test_output_path_unwritable(tmp_path: Path) -> None:
    # /proc refuses new folders even for root.
    result = _invoke(["build", "--lod", "2", "-o", "/proc/planetbake-test"])
    assert result.exit_code == 2
    assert "/proc" in result.stderr
    assert not Path("/proc/planetbake-test").exists()


def test_lod_too_big_is_refused_before_allocation(tmp_path: Path) -> None:
    result = _invoke(["build", "--lod", "14", "-o", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert "LOD level 14 needs about" in result.stderr
    assert "GiB" in result.stderr
    assert not (tmp_path / "out").exists()


def test_bad_flag_value_is_exit_2(tmp_path: Path) -> None:
    result = _invoke(["build", "--seed", "-5", "-o", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert not (tmp_path / "out").exists()


def test_internal_error_is_exit_1_without_traceback(tmp_path: Path, monkeypatch) -> None:
    import planetbake.pipeline as pipeline

    def boom(preset, state):
        raise RuntimeError("kaboom")

    monkeypatch.setattr(pipeline, "STAGES", [("boom", boom)])
    result = _invoke(["build", "--lod", "2", "-o", str(tmp_path / "out")])
    assert result.exit_code == 1
    assert "internal error: RuntimeError: kaboom" in result.stderr
    assert "Traceback" not in result.output
    with pytest.raises(RuntimeError, match="kaboom"):
        _invoke(["build", "--lod", "2", "-o", str(tmp_path / "out"), "--debug"])
    assert not (tmp_path / "out").exists()


def test_error_message_names_file_for_builtin(tmp_path: Path) -> None:
    preset = tmp_path / "p.yaml"
    preset.write_text(
        textwrap.dedent("""\
        palette:
          blend: 2
        """)
    )
    result = _invoke(["build", str(preset), "-o", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert f"{preset}:2: palette.blend:" in result.stderr


# --- hostile and careless input (issue 11): presets ------------------------------------


def _one_line_error(result, exit_code: int = 2) -> str:
    """The single stderr line of a refused command; asserts the exit status and the shape."""
    assert result.exit_code == exit_code, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("planetbake: error: "), lines[0]
    assert "Traceback" not in result.output
    return lines[0]


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_device_as_preset_is_refused_without_reading(tmp_path: Path, device: str) -> None:
    message = _one_line_error(_invoke(["build", device, "-o", str(tmp_path / "out")]))
    assert f"{device}: is not a regular file" in message
    assert not (tmp_path / "out").exists()


def test_fifo_as_preset_does_not_hang(tmp_path: Path) -> None:
    import os

    fifo = tmp_path / "p.yaml"
    os.mkfifo(fifo)  # nobody writes to it: opening it for reading would block forever
    message = _one_line_error(_invoke(["build", str(fifo), "-o", str(tmp_path / "out")]))
    assert f"{fifo}: is not a regular file" in message


def test_folder_as_preset(tmp_path: Path) -> None:
    folder = tmp_path / "p.yaml"
    folder.mkdir()
    message = _one_line_error(_invoke(["build", str(folder), "-o", str(tmp_path / "out")]))
    assert "p.yaml" in message and "directory" in message


def test_preset_over_the_size_limit(tmp_path: Path) -> None:
    preset = tmp_path / "big.yaml"
    preset.write_text("description: x\n" + "# padding\n" * 120_000)  # 1.2 MB > 1 MiB
    message = _one_line_error(_invoke(["build", str(preset), "-o", str(tmp_path / "out")]))
    assert "over the 1.0 MiB limit" in message


def test_preset_that_is_not_utf8(tmp_path: Path) -> None:
    preset = tmp_path / "latin1.yaml"
    preset.write_bytes("seed: 2\ndescription: caf\xe9\n".encode("latin-1"))
    message = _one_line_error(_invoke(["build", str(preset), "-o", str(tmp_path / "out")]))
    assert f"{preset}:2: is not UTF-8 text (byte 0xe9" in message


def _bomb(kind: str, levels: int = 9) -> str:
    """A "billion laughs": each level refers nine times to the one before (9**levels leaves)."""
    if kind == "list":
        rows = ["l0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
        rows += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, levels)]
    else:
        rows = ["l0: &l0 {a: lol, b: lol, c: lol}"]
        rows += [
            f"l{i}: &l{i} {{{', '.join(f'k{j}: *l{i - 1}' for j in range(9))}}}"
            for i in range(1, levels)
        ]
    return "description:\n" + "".join(f"  {row}\n" for row in rows)


@pytest.mark.parametrize("kind", ["list", "map"])
def test_alias_bomb_is_refused_while_composing(tmp_path: Path, kind: str) -> None:
    preset = tmp_path / "bomb.yaml"
    preset.write_text(_bomb(kind))
    message = _one_line_error(_invoke(["build", str(preset), "-o", str(tmp_path / "out")]))
    # Refused at the alias that takes the expanded count past 20,000 nodes: in l4, on line 6.
    assert f"{preset}:6: the document stands for more than 20,000 nodes" in message
    assert len(message) < 300 + len(str(preset))


@pytest.mark.parametrize(
    ("text", "line", "key", "needle"),
    [
        ("seed: 1:30\n", 1, "seed", "valid integer (got '1:30')"),  # YAML 1.1 read 90
        ("description: !!binary aGVsbG8=\n", 1, "description", "tag '!!binary' is not allowed"),
        ("description: !!timestamp 2001-12-14\n", 1, "description", "!!timestamp"),
        ("description: !!set {a, b}\n", 1, "description", "!!set"),
        ("description: !!omap [a: 1]\n", 1, "description", "!!omap"),
        ("description: !python/name:os.system x\n", 1, "description", "is not allowed"),
        ('seed: 2\ndescription: "a\\0b"\n', 2, "description", "control character U+0000"),
        ('description: "bell\\a"\n', 1, "description", "control character U+0007"),
        ("ocean:\n  enabled: no\n", 2, "ocean.enabled", "write true or false"),
        ("seed: " + "7" * 5000 + "\n", 1, "seed", "5,000 digits, over the limit of 32"),
        ("? [a, b]\n: 1\n", 1, None, "a key must be a name, got a list"),
        ("planet:\n  ? {a: 1}\n  : 2\n", 2, "planet", "got a mapping"),
        ("description: !!int {a: 1}\n", 1, "description", "tag '!!int' does not fit a mapping"),
        ("description: !!map [1]\n", 1, "description", "tag '!!map' does not fit a list"),
    ],
)  # fmt: skip
def test_yaml_outside_the_core_schema_is_refused(tmp_path: Path, text, line, key, needle) -> None:
    preset = tmp_path / "p.yaml"
    preset.write_text(text)
    message = _one_line_error(_invoke(["build", str(preset), "-o", str(tmp_path / "out")]))
    assert f"{preset}:{line}: " + (f"{key}: " if key else "") in message
    assert needle in message
    assert not (tmp_path / "out").exists()


def test_raw_control_character_in_the_file(tmp_path: Path) -> None:
    preset = tmp_path / "p.yaml"
    preset.write_bytes(b"seed: 2\n\ndescription: a\x00b\n")
    message = _one_line_error(_invoke(["build", str(preset), "-o", str(tmp_path / "out")]))
    assert f"{preset}:3: holds the control character U+0000" in message


@pytest.mark.parametrize("opener", ["[", "{a: "])
def test_nesting_deeper_than_recursion_is_bad_input(tmp_path: Path, opener: str) -> None:
    closer = "]" if opener == "[" else "}"
    preset = tmp_path / "deep.yaml"
    preset.write_text("seed: 1\ndescription: " + opener * 50_000 + "1" + closer * 50_000 + "\n")
    message = _one_line_error(_invoke(["build", str(preset), "-o", str(tmp_path / "out")]))
    assert f"{preset}:2: nests deeper than 64 levels" in message


def test_huge_string_is_not_echoed(tmp_path: Path) -> None:
    preset = tmp_path / "p.yaml"
    preset.write_text('seed: "' + "x" * 900_000 + '"\n')
    message = _one_line_error(_invoke(["build", str(preset), "-o", str(tmp_path / "out")]))
    assert f"{preset}:1: seed: " in message and "valid integer" in message
    assert len(message) < 200 + len(str(preset))


def test_builtin_name_is_clipped(tmp_path: Path) -> None:
    message = _one_line_error(_invoke(["build", "--preset", "z" * 100_000, "-o", str(tmp_path)]))
    assert "no built-in preset 'zzz" in message and len(message) < 300


def test_preset_default_is_the_embedded_default(tmp_path: Path) -> None:
    named = _invoke(["build", "--preset", "default", "--lod", "2", "--json", "-o", str(tmp_path)])
    assert named.exit_code == 0, named.stderr
    first = (tmp_path / "default" / "planet.glb").read_bytes()
    plain = _invoke(["build", "--lod", "2", "-q", "-o", str(tmp_path / "b")])
    assert plain.exit_code == 0
    assert (tmp_path / "b" / "default" / "planet.glb").read_bytes() == first
    both = _invoke(["build", str(tmp_path / "x.yaml"), "--preset", "default", "-o", str(tmp_path)])
    assert "not both" in _one_line_error(both)


# --- click's own usage errors: one line, exit 2, for every command -------------------------


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["build", "--bogus"], "No such option"),
        (["build", "--seed", "-5"], "Invalid value for '--seed'"),
        (["build", "--lod", "many"], "Invalid value for '--lod'"),
        (["build", "--format", "png"], "Invalid value for '--format'"),
        (["build", "a.yaml", "b.yaml"], "unexpected extra argument"),
        (["presets", "--bogus"], "No such option"),
        (["schema", "extra"], "unexpected extra argument"),
        (["preview"], "Missing argument 'PATH'"),
        (["preview", "x", "--pitch", "100"], "Invalid value for '--pitch'"),
        (["preview", "x", "--yaw"], "requires an argument"),
        (["check"], "Missing argument 'FOLDER'"),
        (["check", "x", "--junit"], "requires an argument"),
        (["no-such-command"], "No such command"),
        (["--bogus"], "No such option"),
    ],
)
def test_usage_errors_are_one_line(args: list[str], needle: str) -> None:
    message = _one_line_error(_invoke(args))
    assert needle in message


def test_usage_error_value_with_newlines_stays_one_line() -> None:
    message = _one_line_error(_invoke(["build", "--seed", "1\n2\n" + "9" * 10_000]))
    assert "Invalid value for '--seed'" in message and len(message) < 300


def test_bare_command_still_shows_help() -> None:
    result = CliRunner().invoke(main, [])
    assert "Usage:" in result.output and "build" in result.output


# --- round two (issue 26) ------------------------------------------------------------


@pytest.mark.parametrize(
    "text, line, words",
    [
        ("planet:\n  lods: [3, 2]\n radius: 2\n", 3, "indentation does not match"),
        ("vegetation:\n  - kind: bush\n    size: 0.1\n   spacing: 0.2\n", 4,
         "indentation does not match"),
        ("planet:\n\tlods: [3]\n", 2, "a tab; YAML indents with spaces"),
        ("planet: lods: [3]\n", 1, "a second ': ' on one line"),
    ],
    ids=["dedented", "list-item", "tab", "two-colons"],
)  # fmt: skip
def test_yaml_slips_are_named_in_plain_words(tmp_path: Path, text, line, words) -> None:
    preset = tmp_path / "p.yaml"
    preset.write_text(text)
    result = _invoke(["build", str(preset), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2
    (message,) = result.stderr.splitlines()
    assert message.startswith(f"planetbake: error: {preset}:{line}: YAML syntax error: ")
    assert words in message, message
    assert "<block end>" not in message.split("(")[0]  # plain words first, PyYAML's after


@pytest.mark.parametrize("command", ["build", "catalogue"])
def test_an_output_path_over_path_max_is_bad_input(tmp_path: Path, command: str) -> None:
    # 25 components of 200 bytes: each within NAME_MAX, the whole over PATH_MAX.
    out = "/".join(["d" * 200] * 25)
    cat = tmp_path / "cat.yaml"
    cat.write_text("presets: [default]\nlod: 1\n")
    args = ["build", "--lod", "1"] if command == "build" else ["catalogue", str(cat)]
    result = _invoke([*args, "-o", str(tmp_path / out), "-q"])
    assert result.exit_code == 2, result.output
    (message,) = result.stderr.splitlines()
    assert "PATH_MAX" in message and len(message) < 400, message
    assert not (tmp_path / ("d" * 200)).exists()


def test_an_internal_errors_message_is_one_short_line(tmp_path: Path, monkeypatch) -> None:
    import planetbake.pipeline as pipeline

    def boom(preset, state):
        raise RuntimeError("x" * 5000 + "\nsecond line")

    monkeypatch.setattr(pipeline, "STAGES", [("boom", boom)])
    result = _invoke(["build", "--lod", "2", "-o", str(tmp_path / "out")])
    assert result.exit_code == 1
    (message,) = result.stderr.splitlines()
    assert message.startswith("planetbake: internal error: RuntimeError: ") and len(message) < 400


@pytest.mark.parametrize("args", [["targets"], ["targets", "--json"], ["presets"], ["schema"]])
def test_a_closed_stdout_ends_the_command_quietly(args: list[str]) -> None:
    # `planetbake targets | head -1` ended in "internal error: BrokenPipeError" (exit 1).
    import os
    import subprocess
    import sys

    from tests.helpers import ROOT

    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first line
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "planetbake", *args],
            stdout=write,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            check=False,
        )
    finally:
        os.close(write)
    assert (proc.returncode, proc.stderr) == (141, "")
