"""NVIDIA's USD asset validator (omniverse-asset-validator, every default rule, every
variant) finds nothing in a bake of each USD target (issue 25 item 5).

Its IndexedPrimvarChecker wanted every non-constant primvar with a repeated value
indexed, and its ManifoldChecker found edges of more than two faces in simplified
palm and tree LODs and bowtie vertices at a segmented palm trunk's joints; both
are fixed in the files, none is explained away. The preset keeps the instance
counts small (the validator visits every composed prim: a Unity bake of the
default preset, one instanceable reference per instance, takes it many minutes)
while every asset kind that had a warning is there.
"""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from planetbake.targets import TARGETS
from tests.helpers import run_cli

pytestmark = pytest.mark.bake

FEW = """\
name: few
vegetation:
  - {kind: palm, count: 12}
  - {kind: broadleaf, count: 12}
  - {kind: dead, count: 12}
  - {kind: conifer, count: 12}
rocks: {count: 12}
ring: {enabled: true, count: 24}
"""

USD_TARGETS = [name for name, t in TARGETS.items() if "usdc" in t.allowed_formats]


@pytest.fixture(scope="module")
def engine():
    pytest.importorskip("omni.asset_validator")  # requirements/dev.lock pins it
    from omni.asset_validator import ValidationEngine

    logging.getLogger("omni.asset_validator").setLevel(logging.WARNING)
    return ValidationEngine(variants=True)  # the default rules, every variant selection


@pytest.mark.parametrize("target", USD_TARGETS)
def test_the_asset_validator_finds_nothing(target: str, engine, tmp_path: Path) -> None:
    preset = tmp_path / "few.yaml"
    preset.write_text(FEW)
    out = tmp_path / "out"
    args = ["build", str(preset), "--target", target, "--format", "usdc", "--lod", "3"]
    result = run_cli(*args, "-o", str(out), "-q")
    assert result.exit_code == 0, result.output
    issues = [
        f"{type(i.rule).__name__ if not isinstance(i.rule, type) else i.rule.__name__}: "
        f"{i.message} ({i.at})"
        for i in engine.validate(str(out / "few" / "planet.usdc")).issues()
    ]
    assert issues == [], issues[:10]


WET = """\
name: wet
seed: 7
planet: {lods: [5, 4, 3]}
terrain: {offset: -0.15, max_deformation: 0.1}
climate: {}
erosion: {steps: 2}
rivers: {min_lake: 0.0001}
rocks: {count: 12}
clouds: {enabled: false}
ring: {enabled: false}
"""


@pytest.mark.parametrize("target", ["generic", "unreal"])
def test_rivers_and_lakes_are_components_the_validator_finds_clean(
    target: str, engine, tmp_path: Path
) -> None:
    """Rivers and lakes (issue 23) are their own components, laid out as the ocean is:
    kind component under the assembly, their own asset layer, no LOD variants."""
    from pxr import Kind, Usd

    preset = tmp_path / "wet.yaml"
    preset.write_text(WET)
    out = tmp_path / "out"
    args = ["build", str(preset), "--target", target, "--format", "usdc"]
    result = run_cli(*args, "-o", str(out), "-q")
    assert result.exit_code == 0, result.output
    scene = out / "wet" / "planet.usdc"
    stage = Usd.Stage.Open(str(scene))
    for name, role in (("ocean", "ocean"), ("rivers", "river"), ("lakes", "lake")):
        prim = stage.GetPrimAtPath(f"/wet/{name}")
        assert Usd.ModelAPI(prim).GetKind() == Kind.Tokens.component, name
        assert prim.GetCustomDataByKey("planetbake:role") == role
        assert not prim.GetVariantSets().GetNames()
        assert (out / "wet" / "assets" / f"planet_{name}.usdc").is_file()
    issues = [
        f"{type(i.rule).__name__ if not isinstance(i.rule, type) else i.rule.__name__}: "
        f"{i.message} ({i.at})"
        for i in engine.validate(str(scene)).issues()
    ]
    assert issues == [], issues[:10]
