"""The climate and its biomes (terrain/climate.py, the preset's ``climate``): temperature
by latitude and altitude, moisture by the distance to the ocean over the mesh graph and
its rain shadow, the Whittaker-style table, rock and ocean, the colours, and the preset
staying as it was without a climate."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planetbake.geometry.icosphere import icosphere
from planetbake.preset.model import Climate, Preset
from planetbake.resources import estimate_stages
from planetbake.terrain import climate as cl
from planetbake.terrain.erosion import surface
from planetbake.terrain.palette import color_by_altitude

DEFAULT = Climate()


def _sphere(level: int = 5):  # type: ignore[no-untyped-def]
    sphere = icosphere(level)
    unit = np.ascontiguousarray(sphere.vertices, np.float64)
    return unit, surface(unit, sphere.faces).graph


def _params(**changes: float) -> cl.ClimateParams:
    return Climate(**changes).params(0.2)  # type: ignore[arg-type]


# --- the table ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("t", "m", "name"),
    [
        (-30, 0.5, "ice"), (-10, 0.9, "tundra"), (-2, 0.5, "taiga"),
        (-2, 0.1, "grassland"),  # cold steppe: too dry for taiga
        (10, 0.1, "desert"), (10, 0.3, "grassland"), (10, 0.6, "temperate_forest"),
        (24, 0.1, "desert"), (24, 0.4, "savanna"), (24, 0.8, "rainforest"),
        (60, 1.0, "rainforest"),  # the open ends: above 100 degrees, moisture 1 itself
    ],
)  # fmt: skip
def test_the_built_in_table_is_whittaker_s(t: float, m: float, name: str) -> None:
    p = _params()
    got = cl.classify(np.array([float(t)]), np.array([m]), p.biomes)
    assert p.names[int(got[0])] == name


def test_the_built_ins_name_the_issue_s_biomes_and_cover_the_plane() -> None:
    p = _params()
    wanted = {"ice", "tundra", "taiga", "temperate_forest", "grassland", "desert", "savanna"}
    assert wanted | {"rainforest"} <= set(p.names) and p.names[-2:] == ("rock", "ocean")
    t, m = np.meshgrid(np.linspace(-60, 60, 241), np.linspace(0, 1, 101))
    got = cl.classify(t.ravel(), m.ravel(), p.biomes)
    # Every table row but the last holds the points it says; the last takes the rest.
    for i, b in enumerate(p.biomes[:-1]):
        inside = (t.ravel() >= b.temperature[0]) & (t.ravel() < b.temperature[1])
        inside &= (m.ravel() >= b.moisture[0]) & (m.ravel() < b.moisture[1])
        earlier = np.isin(got, np.arange(i))
        assert (got[inside & ~earlier] == i).all(), b.name
    assert set(np.unique(got)) == set(range(len(p.biomes)))


def test_the_last_row_takes_what_no_row_holds() -> None:
    bands = [{"color": "#ffffff", "weight": 1}]
    table = Climate.model_validate(
        {
            "biomes": [
                {"name": "hot", "temperature": [20, 100], "bands": bands},
                {"name": "rest", "temperature": [-100, -50], "bands": bands},
            ]
        }
    ).params(0.0)
    got = cl.classify(np.array([30.0, 0.0, -60.0]), np.array([0.5, 0.5, 0.5]), table.biomes)
    assert got.tolist() == [0, 1, 1]


def test_rock_by_slope_and_ocean_below_the_sea() -> None:
    p = _params(rock_slope=40.0)
    t, m = np.full(4, 10.0), np.full(4, 0.6)
    cos = np.cos(np.radians([0.0, 39.0, 41.0, 80.0]))
    alt = np.array([1.1, 1.1, 1.1, 0.9])
    got = cl.biome_indices(t, m, alt, cos, 1.0, p)
    assert [p.names[i] for i in got] == ["temperate_forest", "temperate_forest", "rock", "ocean"]
    assert p.names[cl.biome_indices(t, m, alt, cos, None, p)[3]] == "rock"  # no ocean: no sea


def test_colours_are_the_biome_s_bands_and_the_rock_s() -> None:
    p = Climate().params(0.0)  # blend 0: no border fades
    t = np.array([24.0, 24.0, 10.0])
    m = np.array([0.8, 0.1, 0.6])
    alt = np.array([1.05, 1.02, 1.07])
    biome = cl.biome_indices(t, m, alt, np.ones(3), 1.0, p)
    biome[2] = len(p.biomes)  # rock
    got = cl.land_colors(t, m, alt, biome, 1.0, 1.1, p, 0.0)
    for k in range(2):
        want = color_by_altitude(alt[k : k + 1], 1.0, 1.1, p.biomes[biome[k]].bands)
        assert got[k].tobytes() == want[0].tobytes()
    assert got[2].tobytes() == color_by_altitude(alt[2:], 1.0, 1.1, p.rock)[0].tobytes()


def test_a_border_blends_between_the_two_biomes() -> None:
    p = Climate().params(1.0)
    alt = np.full(3, 1.05)
    t = np.array([24.0, 24.0, 24.0])
    m = np.array([0.3, 0.6, 0.9])  # savanna, the savanna | rainforest border, rainforest
    got = cl.biome_colors(t, m, alt, 1.0, 1.1, p, 1.0)
    sav = color_by_altitude(alt[:1], 1.0, 1.1, p.biomes[p.names.index("savanna")].bands)[0]
    rain = color_by_altitude(alt[:1], 1.0, 1.1, p.biomes[p.names.index("rainforest")].bands)[0]
    assert np.allclose(got[0], sav) and np.allclose(got[2], rain)
    assert np.allclose(got[1], 0.5 * (sav + rain))


# --- temperature and moisture ----------------------------------------------------------


def test_temperature_falls_with_latitude_and_altitude() -> None:
    unit, graph = _sphere(4)
    flat = np.zeros(len(unit))
    p = _params(temperature_noise=0.0, equator=30.0, pole=-20.0, lapse=40.0)
    ocean = np.zeros(len(unit), bool)
    low = cl.climate(unit, flat, 0.0, ocean, graph, p, 1).temperature
    y2 = unit[:, 1] ** 2
    assert np.allclose(low, 30.0 - 50.0 * y2)
    high = cl.climate(unit, flat + 0.25, 0.0, ocean, graph, p, 1).temperature
    assert np.allclose(low - high, 40.0 * 0.25)
    under = cl.climate(unit, flat - 0.5, 0.0, ocean, graph, p, 1).temperature
    assert (under == low).all()  # no lapse below the sea


def test_moisture_falls_with_the_distance_to_the_ocean_along_the_surface() -> None:
    unit, graph = _sphere(5)
    ocean = unit[:, 0] > 0.5  # a cap of sea
    p = _params(moisture_noise=0.0, reach=0.3)
    m = cl.climate(unit, np.zeros(len(unit)), 0.0, ocean, graph, p, 2).moisture
    d = cl.ocean_distance(graph, unit, ocean, np.zeros(len(unit)), 0.0, 0.0)
    assert (d[ocean] == 0).all() and (m[ocean] == 1).all()
    order = np.argsort(d, kind="stable")
    assert (np.diff(m[order]) <= 0).all()  # never wetter farther away
    # Along the surface: the far side is about pi - acos(0.5) from the cap's edge.
    far = np.argmin(unit[:, 0])
    assert 2.0 < d[far] < 2.2
    assert m[far] < 0.001


def test_no_ocean_leaves_the_noise_alone() -> None:
    unit, graph = _sphere(3)
    p = _params(moisture_noise=0.5)
    m = cl.climate(unit, np.zeros(len(unit)), 0.0, np.zeros(len(unit), bool), graph, p, 3)
    assert m.moisture.max() <= 0.5 and m.moisture.min() >= 0.0


def test_the_rain_shadow_dries_the_land_upwind_and_behind_a_ridge() -> None:
    unit, graph = _sphere(5)
    ocean = unit[:, 0] > 0.7  # a sea around +X on the equator
    flat = np.zeros(len(unit))
    near_equator = np.abs(unit[:, 1]) < 0.2
    # The trades blow west: at +X, towards +Z; land at +Z is downwind of the sea.
    wind = cl.wind_directions(np.array([[1.0, 0.0, 0.0], [0.0, 0.7, 0.714]]))
    assert np.allclose(wind[0], [0.0, 0.0, 1.0]) and wind[1, 0] > 0  # westerlies at 44 deg
    downwind = near_equator & (unit[:, 2] > 0.4) & (unit[:, 0] > 0.3) & ~ocean
    upwind = near_equator & (unit[:, 2] < -0.4) & (unit[:, 0] > 0.3) & ~ocean
    still = cl.ocean_distance(graph, unit, ocean, flat, 0.0, 0.0)
    windy = cl.ocean_distance(graph, unit, ocean, flat, 3.0, 0.0)
    assert abs(still[downwind].mean() - still[upwind].mean()) < 0.02  # symmetric without
    assert (windy >= still).all()
    assert windy[upwind].mean() > 2.0 * windy[downwind].mean()
    # A ridge between the sea and the land beyond: only the land behind it dries.
    ridge = np.where((unit[:, 0] > 0.35) & (unit[:, 0] < 0.5), 0.8, 0.0)
    climbed = cl.ocean_distance(graph, unit, ocean, ridge, 0.0, 0.5)
    before = (unit[:, 0] >= 0.5) & ~ocean
    behind = (unit[:, 0] < 0.3) & (unit[:, 0] > 0.0)
    assert (climbed[before] == still[before]).all()
    assert (climbed[behind] - still[behind]).min() > 0.3 * 0.8


def test_the_climate_is_the_same_bits_for_the_same_seed() -> None:
    unit, graph = _sphere(4)
    h = np.sin(7 * unit[:, 0]) * 0.5
    p = _params(wind=2.0, uphill=0.3)
    a = cl.climate(unit, h, 0.0, h < 0, graph, p, 11)
    b = cl.climate(unit, h, 0.0, h < 0, graph, p, 11)
    c = cl.climate(unit, h, 0.0, h < 0, graph, p, 12)
    assert a.temperature.tobytes() == b.temperature.tobytes()
    assert a.moisture.tobytes() == b.moisture.tobytes()
    assert a.moisture.tobytes() != c.moisture.tobytes()


# --- the preset ------------------------------------------------------------------------


def test_presets_without_a_climate_keep_their_canonical_form() -> None:
    p = Preset.model_validate({"vegetation": [{"kind": "palm"}], "rocks": {}})
    data = p.canonical()
    assert "climate" not in data
    assert "biomes" not in data["vegetation"][0] and "biomes" not in data["rocks"]
    assert p.section("climate") is None
    on = Preset.model_validate({"climate": {}, "rocks": {"biomes": ["desert", "rock"]}})
    assert on.canonical()["rocks"]["biomes"] == ["desert", "rock"]
    assert json.loads(json.dumps(on.canonical()))["climate"]["biomes"][0]["name"] == "ice"
    assert Preset.model_validate(on.canonical()).canonical() == on.canonical()
    off = Preset.model_validate({"climate": {"enabled": False}})
    assert off.section("climate") is None


def test_the_memory_guard_counts_the_climate() -> None:
    base = Preset.model_validate({"planet": {"lods": [8, 6]}})
    with_climate = Preset.model_validate({"planet": {"lods": [8, 6]}, "climate": {}})
    extra = estimate_stages(with_climate)["planet"] - estimate_stages(base)["planet"]
    assert extra == 80 * 20 * 4**8
