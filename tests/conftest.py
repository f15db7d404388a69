"""Shared fixtures: the CLI runner, the Khronos validator, baked built-in presets."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner

from planetbake.cli import main
from planetbake.preset import builtin_names

ROOT = Path(__file__).resolve().parents[1]
VALIDATOR = ROOT / "tools" / "gltf_validate.mjs"


def run_cli(*args: str):
    """Invoke the CLI in-process; returns click's Result (exit_code, stdout, stderr)."""
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def tree(folder: Path) -> dict[str, bytes]:
    """Every file below ``folder`` by relative path (hidden ones included)."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def run_node(script: Path, paths: list[Path], *, what: str, exit_zero: bool = True) -> list[dict]:
    """Run the Node ``script`` on ``paths``: its JSON report lines, one per file in order.

    The scripts (tools/gltf_validate.mjs, tests/js/load_gltf.mjs) print one JSON
    line per file; fewer lines, or (``exit_zero``) a non-zero exit, fail the test
    with Node's stderr. The validator exits 1 for a file with errors, which the
    tests of invalid files read from its reports."""
    proc = subprocess.run(
        ["node", str(script), *map(str, paths)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    reports = [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]
    assert (proc.returncode == 0 or not exit_zero) and len(reports) == len(paths), (
        f"{what} failed: {proc.stderr[-2000:]}"
    )
    return reports


@pytest.fixture(scope="session")
def validate_gltf():
    """Run the Khronos glTF-Validator (npm gltf-validator) on files; one report per file."""

    def run(paths: list[Path]) -> list[dict]:
        return run_node(VALIDATOR, paths, what="validator", exit_zero=False)

    return run


@pytest.fixture(scope="session")
def baked(tmp_path_factory) -> dict[str, Path]:
    """Every built-in preset and the embedded default, baked once through the CLI."""
    root = tmp_path_factory.mktemp("baked")
    out: dict[str, Path] = {}
    result = run_cli("build", "-o", str(root), "--quiet")
    assert result.exit_code == 0, result.output
    out["default"] = root / "default"
    for name in builtin_names():
        result = run_cli("build", "--preset", name, "-o", str(root), "--quiet")
        assert result.exit_code == 0, result.output
        out[name] = root / name
    return out


# The level every bake of the target matrix uses (tests/test_targets.py, tests/test_threejs.py):
# low enough that 6 presets x 6 targets bake in about a minute on 2 cores.
MATRIX_LOD = 3


@pytest.fixture(scope="session")
def target_bake(tmp_path_factory):
    """``bake(preset, target)``: the folder of built-in ``preset`` ("default": the embedded
    one) baked through the CLI for ``target`` at ``--lod MATRIX_LOD``, once per session."""
    root = tmp_path_factory.mktemp("targets")
    done: dict[tuple[str, str], Path] = {}

    def bake(preset: str, target: str) -> Path:
        if (preset, target) not in done:
            out = root / target
            chosen = [] if preset == "default" else ["--preset", preset]
            result = run_cli(
                "build", *chosen, "--target", target, "--lod", str(MATRIX_LOD),
                "-o", str(out), "--quiet",
            )  # fmt: skip
            assert result.exit_code == 0, result.output
            done[preset, target] = out / preset
        return done[preset, target]

    return bake
