"""Issue 23 item 6, the look: what a close-up shows, held as properties of the bake.

A layer that places nothing says so and writes nothing of itself.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planetbake.gltf import document, walk
from tests.helpers import run_cli

EMPTY = """\
planet: {lods: [3, 2]}
vegetation:
  - {kind: palm, latitude: [89.99, 90]}   # nowhere to stand
  - {kind: bush, height: [0, 2], max_slope: 90}
clouds: {enabled: false}
ring: {enabled: false}
"""


@pytest.mark.bake
def test_a_layer_that_places_nothing_warns_once_and_writes_no_prototypes(tmp_path: Path) -> None:
    preset = tmp_path / "p.yaml"
    preset.write_text(EMPTY)
    result = run_cli(
        "build", str(preset), "-o", str(tmp_path), "--format", "glb", "--format", "usda"
    )
    assert result.exit_code == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines() if "warning" in line]
    assert warnings == [
        "planetbake: warning: p: vegetation[0] (palm) placed no instances;"
        " no prototypes written for it"
    ]
    folder = tmp_path / "p"
    files = sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())
    assert not [f for f in files if "palm" in f], files
    assert [f for f in files if "bush" in f]  # the other layer is written
    names = {d.name for d in walk.draws(document.load(folder / "planet.glb"))}
    assert not [n for n in names if "palm" in n] and [n for n in names if "bush" in n]
    usd = "".join(p.read_text() for p in folder.rglob("*.usda"))
    assert "palm_0" not in usd and "bush_0" in usd  # prototype names (the preset names both)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert "palm" not in json.dumps({k: v for k, v in manifest.items() if k != "preset"})
    # --json keeps stdout for the summary, which lists the warning too; -q silences it.
    as_json = run_cli("build", str(preset), "-o", str(tmp_path), "--format", "glb", "--json")
    assert json.loads(as_json.stdout)["warnings"] == [warnings[0].split("warning: ", 1)[1]]
    assert as_json.stderr.count("warning") == 1
    quiet = run_cli("build", str(preset), "-o", str(tmp_path), "--format", "glb", "-q")
    assert quiet.exit_code == 0 and quiet.stderr == ""


def _ground(folder: Path) -> dict[str, np.ndarray]:
    """{layer name: (n, 3) instance positions} of a bake's ground instancers (LOD0)."""
    out: dict[str, list[np.ndarray]] = {}
    for d in walk.draws(document.load(folder / "planet.glb"), 0):
        if d.instances is not None and d.role is not None and d.role.value == "ground":
            pts = np.asarray(d.instances.positions, np.float64) @ d.world[:3, :3].T + d.world[:3, 3]
            out.setdefault(d.name.rsplit("_", 1)[0], []).append(pts)
    return {k: np.concatenate(v) for k, v in out.items()}


@pytest.mark.bake
def test_rocks_keep_their_clearance_from_every_plant(tmp_path: Path) -> None:
    """The default world: no rock closer than its clearance (0.02 radii) to a tree, bush
    or palm, and no plant closer than its own to one of an earlier layer."""
    result = run_cli("build", "-o", str(tmp_path), "--format", "glb", "--lod", "4", "-q")
    assert result.exit_code == 0, result.stderr
    layers = _ground(tmp_path / "default")
    rocks = layers.pop("rocks_rock")
    plants = np.concatenate(list(layers.values()))
    assert len(rocks) > 50 and len(plants) > 200
    gap = np.sqrt(((rocks[:, None] - plants[None]) ** 2).sum(axis=2)).min()
    assert gap >= 0.02 * 0.99, gap  # bases sink a hair along the normal


@pytest.mark.parametrize("kind", ["broadleaf", "conifer", "palm", "bush", "cactus", "dead"])
def test_a_tree_layer_sets_foliage_and_bark_colours_not_tints(kind: str) -> None:
    """Orange foliage is orange (the colour replaces the species' green; ``diffuse``
    multiplies it and gave olive), and the bark is the bark asked for; the shape stays."""
    from planetbake.assets.trees import SPECIES
    from planetbake.color import srgb_to_linear
    from planetbake.layers.vegetation import TreeLayer

    layer = TreeLayer(kind=kind, foliage="#e07020", bark="#3050a0")
    stock = SPECIES[kind](None, 5)
    mine = SPECIES[kind](layer.params(), 5)
    assert np.array_equal(stock.positions, mine.positions)
    species = SPECIES[kind]
    for wanted, fields in ((layer.foliage, species.foliage), (layer.bark, species.bark)):
        if not fields:
            continue
        target = srgb_to_linear(wanted)
        # Each corner's colour is the base colour times a brightness jitter: its
        # direction (the hue) is the base's.
        c = mine.colors[:, :3].astype(np.float64)
        unit = c / np.linalg.norm(c, axis=1)[:, None]
        near = unit @ (target / np.linalg.norm(target))
        assert (near > 0.9999).mean() > 0.2, (kind, fields)
    assert TreeLayer(kind=kind).params() is None  # no colours: the species' own, as before


def test_a_rock_layer_sets_its_colour() -> None:
    from planetbake.assets import rock
    from planetbake.color import srgb_to_linear
    from planetbake.layers.rocks import RockLayer

    mine = rock(RockLayer(color="#b5653a").params(), 3)
    c = mine.colors[:, :3].astype(np.float64)
    target = srgb_to_linear((0xB5 / 255, 0x65 / 255, 0x3A / 255))
    cos = (c / np.linalg.norm(c, axis=1)[:, None]) @ (target / np.linalg.norm(target))
    assert cos.min() > 0.9999 and np.array_equal(mine.positions, rock(None, 3).positions)
    assert RockLayer().params() is None


BY_BIOME = """\
seed: 7
planet: {lods: [5, 4]}
climate: {}
vegetation: []
rocks:
  size: 0.01
  spacing: 0.03
  by_biome:
    desert: {color: "#b87848", size: 0.004}
    grassland: {size: 0.02}
clouds: {enabled: false}
ring: {enabled: false}
"""


@pytest.mark.bake
def test_rocks_take_their_biome_s_colour_and_size(tmp_path: Path, validate_gltf) -> None:
    """A biome that sets a colour has its own rock prototypes (``rock_<v>_<biome>``) in
    it; a biome that sets a size alone keeps the layer's meshes at its size; the sites
    are those of the layer without ``by_biome``."""
    from planetbake.color import srgb_to_linear

    def bake(text: str, name: str) -> dict[str, walk.Draw]:
        (tmp_path / f"{name}.yaml").write_text(text)
        result = run_cli("build", str(tmp_path / f"{name}.yaml"), "-o", str(tmp_path), "-q")
        assert result.exit_code == 0, result.stderr
        files = sorted((tmp_path / name).rglob("*.glb"))
        for report in validate_gltf(files):
            assert (report["numErrors"], report["numWarnings"]) == (0, 0), report["messages"]
        gf = document.load(tmp_path / name / "planet.glb")
        return {d.name: d for d in walk.draws(gf, 0) if d.instances is not None}

    mine = bake(BY_BIOME, "mine")
    looks = BY_BIOME[BY_BIOME.index("  by_biome:") : BY_BIOME.index("clouds:")]
    plain = bake(BY_BIOME.replace(looks, ""), "plain")
    assert set(plain) == {f"rocks_rock_{v}" for v in range(3)}
    assert set(mine) == set(plain) | {f"rocks_rock_{v}_desert" for v in range(3)}
    desert = mine["rocks_rock_0_desert"]
    target = srgb_to_linear((0xB8 / 255, 0x78 / 255, 0x48 / 255))
    c = desert.colors.astype(np.float64)[:, :3]
    cos = (c / np.linalg.norm(c, axis=1)[:, None]) @ (target / np.linalg.norm(target))
    assert cos.min() > 0.999

    def scales(draws: dict[str, walk.Draw], names: list[str]) -> np.ndarray:
        return np.concatenate([draws[n].instances.scales[:, 1] for n in names if n in draws])

    small = scales(mine, [f"rocks_rock_{v}_desert" for v in range(3)])
    assert small.size and small.max() <= 0.004 * 1.2 + 1e-6
    every = scales(mine, list(mine))
    assert every.max() > 0.01 * 1.2  # grassland's are larger than the layer's
    positions = [np.concatenate([d.instances.positions for d in x.values()]) for x in (mine, plain)]
    dirs = [p / np.linalg.norm(p, axis=1)[:, None] for p in positions]
    assert len(dirs[0]) == len(dirs[1])
    assert np.abs(np.sort(dirs[0], axis=0) - np.sort(dirs[1], axis=0)).max() < 1e-3
