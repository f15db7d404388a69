"""Every file of every built-in bake has the bytes recorded in tests/golden/bakes.json.

The determinism promise, said exactly: the same preset and seed give the same
bytes in every file, the manifest included, on this project's pinned
dependencies (requirements/*.lock). A change that is meant to alter output
regenerates the record with ``make golden`` and says why in its commit.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tools.golden_hashes import TARGET, folder_hashes

RECORDED = json.loads(TARGET.read_text())


@pytest.mark.parametrize("name", sorted(RECORDED))
def test_bake_bytes_match_the_record(baked: dict[str, Path], name: str) -> None:
    got = folder_hashes(baked[name])
    want = RECORDED[name]
    assert sorted(got) == sorted(want), "the set of files written changed"
    changed = [rel for rel in want if got[rel] != want[rel]]
    assert not changed, f"{name}: bytes differ from tests/golden/bakes.json in {changed}"
