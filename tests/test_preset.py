"""Presets: built-ins ship as package data, overrides, the schema and presets commands."""

from __future__ import annotations

import json
from importlib import resources

import pytest
from pydantic import ValidationError

from planetbake.preset import Preset, builtin_names, builtin_path, load_preset
from planetbake.preset.loader import load_preset_text, with_overrides
from tests.conftest import ROOT, run_cli


def test_builtins_ship_as_package_data() -> None:
    shipped = resources.files("planetbake") / "presets"
    names = builtin_names()
    assert {"earthlike", "desert", "ice", "volcanic", "archipelago"} <= set(names)
    for name in names:
        assert (shipped / f"{name}.yaml").is_file()
        assert (ROOT / "presets" / f"{name}.yaml").read_bytes() == (
            shipped / f"{name}.yaml"
        ).read_bytes()


def test_builtins_are_visibly_different() -> None:
    presets = [load_preset(builtin_path(n)) for n in builtin_names()]
    palettes = {p.palette.bands for p in presets}
    terrains = {p.terrain for p in presets}
    assert len(palettes) == len(presets) and len(terrains) == len(presets)
    assert all(p.description for p in presets)


def test_name_defaults_to_file_stem(tmp_path) -> None:
    f = tmp_path / "My Planet.yaml"
    f.write_text("seed: 2\n")
    assert load_preset(f).name == "my-planet"


def test_frozen() -> None:
    p = Preset()
    with pytest.raises(ValidationError, match="frozen"):
        p.seed = 3  # type: ignore[misc]


def test_lod_override_keeps_the_chain_below() -> None:
    p = load_preset_text("planet:\n  lods: [6, 5, 4, 3]\n")
    assert with_overrides(p, lod=8).planet.lods == (8, 7, 6, 5)
    assert with_overrides(p, lod=1).planet.lods == (1, 0)
    assert with_overrides(p, seed=9).seed == 9


def test_presets_command_lists_builtins() -> None:
    result = run_cli("presets", "--json")
    rows = json.loads(result.stdout)
    assert [r["name"] for r in rows] == ["default", *builtin_names()]


def test_schema_command_is_json_schema() -> None:
    result = run_cli("schema")
    assert result.exit_code == 0
    schema = json.loads(result.stdout)
    assert schema["type"] == "object"
    assert {"planet", "terrain", "palette", "ocean", "materials", "output", "seed"} <= set(
        schema["properties"]
    )
    assert schema["additionalProperties"] is False


def test_canonical_round_trip() -> None:
    for name in builtin_names():
        p = load_preset(builtin_path(name))
        assert Preset.model_validate(p.canonical()).canonical() == p.canonical()
