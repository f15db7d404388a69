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
        ["'fbm', 'hetero' or 'ridged'"],
        3,
        "terrain.layers[0].kind",
    ),
    "not-a-mapping": ("- 1\n- 2\n", ["must be a mapping"], 1, None),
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
