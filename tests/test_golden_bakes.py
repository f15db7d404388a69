"""Every file of every built-in bake has the bytes recorded in tests/golden/bakes.json.

The determinism promise, said exactly: the same preset and seed give the same
bytes in every file, the manifest included, on this project's pinned
dependencies (requirements/*.lock). A change that is meant to alter output
regenerates the record with ``make golden`` and says why in its commit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tools.golden_hashes import TARGET, folder_hashes

ROOT = Path(__file__).resolve().parents[1]
RECORDED = json.loads(TARGET.read_text())


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_bake_bytes_match_the_record(baked: dict[str, Path], name: str) -> None:
    got = folder_hashes(baked[name])
    want = RECORDED[name]
    assert sorted(got) == sorted(want), "the set of files written changed"
    changed = [rel for rel in want if got[rel] != want[rel]]
    assert not changed, f"{name}: bytes differ from tests/golden/bakes.json in {changed}"


def test_the_console_script_bakes_the_recorded_bytes(tmp_path: Path) -> None:
    """``python -m planetbake`` (the console script's entry, cli.run) gives one OpenBLAS thread
    and a lazier garbage collector; neither may move a bit. Ice has a ring: its rocks' frames are
    (n, 3) @ (3, 3) products, which OpenBLAS computes."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run(
        [sys.executable, "-m", "planetbake", "build", "--preset", "ice", "-o", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    got = folder_hashes(tmp_path / "ice")
    changed = [rel for rel, digest in RECORDED["ice"].items() if got.get(rel) != digest]
    assert sorted(got) == sorted(RECORDED["ice"])
    assert not changed, f"bytes differ from the record in {changed}"
