"""Climate and biomes on the sphere: temperature, moisture, a Whittaker-style table.

Temperature (degrees C) falls with latitude as the annual insolation does (North's
1975 fit S = 1 - 0.482 P2(sin lat) has the shape a + b sin^2 lat): T = equator -
(equator - pole) sin^2(lat) - lapse * (height above sea) + noise. sin(lat) is the
unit vertex's y (the planet's axis is +Y), so no trigonometry is needed. Moisture
(0 dry .. 1 wet) mixes the distance to the ocean along the surface (a Dijkstra
over the finest level's mesh graph: exp(-D / reach)) with a noise; with ``wind``
the distance costs more against the prevailing wind of each latitude band (easterly
trades below 30 degrees, westerlies to 60, polar easterlies above) and uphill, so
land behind high ground in the wind is reached late and dries (a rain shadow).

The biome table is a list of rectangles in (temperature, moisture), the first that
holds a point wins, the last takes what none holds; faces steeper than
``rock_slope`` read as rock and faces below the sea as ocean (ROCK and OCEAN,
the indices after the table's names). Colours come from the biome's own band
table over the altitudes from the sea to the top of the palette's range, blended
across biome borders by averaging the table at four points around the climate
(``fade`` times the palette's blend: a box of that size, the edge a ramp).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import fmath
from ..noise.fractal import FractalParams, fbm
from ..rng import permutation
from .palette import PaletteParams, color_by_altitude

ROCK, OCEAN = "rock", "ocean"  # the names that follow the table's
NOISE = FractalParams(octaves=4, frequency=1.5)
SIN_30, SIN_60 = 0.5, 0.8660254037844386  # |y| of the wind bands' edges
# fBm of 4 octaves stays mostly within +-0.25: moisture's noise is 0.5 + 2 fBm, clipped
# to 0..1, so it spans the table's moisture range.
MOISTURE_GAIN = 2.0


@dataclass(frozen=True, eq=False)
class Biome:
    """One row of the table: its name, temperature range (degrees C, [low, high)),
    moisture range ([low, high), 0..1) and colour bands (``PaletteParams``: linear
    RGB, weights, blend) over the land's altitudes."""

    name: str
    temperature: tuple[float, float]
    moisture: tuple[float, float]
    bands: PaletteParams


@dataclass(frozen=True, eq=False)
class ClimateParams:
    """The preset's ``climate`` (``Climate.params()``); temperatures in degrees C.

    equator, pole: sea-level temperatures; lapse: degrees lost per height unit above
    the sea; temperature_noise: degrees per unit of its noise (an fBm); reach: planet radii over
    which the ocean's moisture falls to 1/e; moisture_noise: the noise's share of
    moisture (0..1); wind: extra cost factor of moving against the prevailing wind
    (0: no rain shadow); uphill: extra cost per height unit climbed; rock_slope:
    degrees; rock: the rock's bands; fade: (degrees, moisture) a blend of 1 fades a
    biome border over; biomes: the table, first match first.
    """

    biomes: tuple[Biome, ...]
    rock: PaletteParams
    equator: float = 28.0
    pole: float = -20.0
    lapse: float = 40.0
    temperature_noise: float = 12.0
    reach: float = 0.06
    moisture_noise: float = 0.5
    wind: float = 0.0
    uphill: float = 0.0
    rock_slope: float = 40.0
    fade: tuple[float, float] = (6.0, 0.12)

    @property
    def names(self) -> tuple[str, ...]:
        """Every biome index's name: the table's, then rock, then ocean."""
        return (*(b.name for b in self.biomes), ROCK, OCEAN)


@dataclass(frozen=True, eq=False)
class Climate:
    """The climate at the finest level's vertices: temperature (V,) degrees C and
    moisture (V,) 0..1, float64, read by every coarser level as a prefix."""

    temperature: np.ndarray
    moisture: np.ndarray
    params: ClimateParams = field(repr=False)


def wind_directions(unit: np.ndarray) -> np.ndarray:
    """(n, 3) unit tangents the prevailing wind blows towards at unit points (n, 3):
    west below 30 degrees of latitude (trades) and above 60 (polar easterlies),
    east between (westerlies); east is normalize(y x p) = (z, 0, -x). Zero at the poles."""
    x, y, z = unit[:, 0], unit[:, 1], unit[:, 2]
    east = np.stack([z, np.zeros_like(y), -x], axis=1)
    length = np.sqrt(z * z + x * x)
    length[length == 0] = 1.0
    east /= length[:, None]
    ay = np.abs(y)
    sign = np.where((ay >= SIN_30) & (ay < SIN_60), 1.0, -1.0)
    return np.ascontiguousarray(east * sign[:, None])


def ocean_distance(
    graph: tuple[np.ndarray, np.ndarray],
    unit: np.ndarray,
    ocean: np.ndarray,
    height: np.ndarray,
    wind: float,
    uphill: float,
) -> np.ndarray:
    """(V,) cost of reaching each vertex from the ocean (``ocean`` (V,) bool) along the
    graph, in radians of chord where there is no wind and no climb; +inf with no ocean."""
    from .._native import hydro

    dist = np.empty(len(unit))
    hydro.dijkstra(
        graph[0],
        graph[1],
        np.ascontiguousarray(unit, np.float64),
        np.ascontiguousarray(ocean, np.uint8),
        wind_directions(unit) if wind else None,
        np.ascontiguousarray(height, np.float64) if uphill else None,
        wind,
        uphill,
        dist,
    )
    return dist


def climate(
    unit: np.ndarray,
    height: np.ndarray,
    sea_level: float,
    ocean: np.ndarray,
    graph: tuple[np.ndarray, np.ndarray],
    params: ClimateParams,
    seed: int,
) -> Climate:
    """Temperature and moisture at unit vertices (V, 3) with heights (V,) (terrain units,
    the sea at ``sea_level``); ocean (V,) bool: where moisture comes from (none: the
    noise alone); graph: the vertices' CSR neighbour lists. Noise streams:
    ``permutation(seed, "climate", "temperature" | "moisture")``."""
    p = params
    y = unit[:, 1]
    above = np.maximum(height - sea_level, 0.0)
    t_noise = fbm(unit, permutation(seed, "climate", "temperature"), NOISE)
    temperature = p.equator - (p.equator - p.pole) * (y * y) - p.lapse * above
    temperature = temperature + p.temperature_noise * t_noise
    m_noise = fbm(unit, permutation(seed, "climate", "moisture"), NOISE)
    m_noise = np.clip(0.5 + MOISTURE_GAIN * m_noise, 0.0, 1.0)
    if ocean.any():
        d = ocean_distance(graph, unit, ocean, height, p.wind, p.uphill)
        wet = fmath.exp(-np.minimum(d, 1e6) / p.reach)
    else:
        wet = np.zeros(len(unit))
    moisture = np.clip((1.0 - p.moisture_noise) * wet + p.moisture_noise * m_noise, 0.0, 1.0)
    return Climate(temperature, moisture, params)


def classify(
    temperature: np.ndarray, moisture: np.ndarray, biomes: tuple[Biome, ...]
) -> np.ndarray:
    """(n,) uint8 index of the first biome whose rectangle holds each (T, m); the last
    biome for a point none holds."""
    out = np.full(temperature.shape, len(biomes) - 1, np.uint8)
    open_ = np.ones(temperature.shape, bool)
    for i, b in enumerate(biomes):
        hit = (
            open_
            & (temperature >= b.temperature[0])
            & (temperature < b.temperature[1])
            & (moisture >= b.moisture[0])
            & (moisture < b.moisture[1])
        )
        out[hit] = i
        open_ &= ~hit
    return out


def biome_colors(
    temperature: np.ndarray,
    moisture: np.ndarray,
    altitude: np.ndarray,
    low: float,
    high: float,
    params: ClimateParams,
    blend: float,
) -> np.ndarray:
    """(n, 3) float64 linear RGB of land at climates (n,) and altitudes (n,): each
    biome's bands over [low, high] (the sea's altitude to the palette's top),
    averaged over (T +- fade_T b / 2, m +- fade_m b / 2) for blend b > 0."""
    if blend > 0:
        dt, dm = 0.5 * blend * params.fade[0], 0.5 * blend * params.fade[1]
        samples = [(-dt, -dm), (dt, -dm), (-dt, dm), (dt, dm)]
    else:
        samples = [(0.0, 0.0)]
    picks = [classify(temperature + a, moisture + b, params.biomes) for a, b in samples]
    out = np.zeros((len(altitude), 3))
    for i, b in enumerate(params.biomes):
        share = np.zeros(len(altitude))
        for pick in picks:
            share += pick == i
        where = np.flatnonzero(share)
        if where.size:
            rgb = color_by_altitude(altitude[where], low, high, b.bands)
            out[where] += rgb * (share[where] / len(picks))[:, None]
    return out


def biome_indices(
    temperature: np.ndarray,
    moisture: np.ndarray,
    altitude: np.ndarray,
    cosines: np.ndarray,
    sea_alt: float | None,
    params: ClimateParams,
) -> np.ndarray:
    """(n,) uint8 index into ``params.names`` of points (faces or vertices) with climates
    (n,), altitudes (n,) and slope cosines (n,) (``slope_cosines``): the table's biome,
    rock where steeper than ``rock_slope``, ocean at or below ``sea_alt`` (None: the
    planet has no ocean)."""
    out = classify(temperature, moisture, params.biomes)
    out[steep(cosines, params.rock_slope)] = len(params.biomes)
    if sea_alt is not None:
        out[altitude <= sea_alt] = len(params.biomes) + 1
    return out


def land_colors(
    temperature: np.ndarray,
    moisture: np.ndarray,
    altitude: np.ndarray,
    biome: np.ndarray,
    low: float,
    high: float,
    params: ClimateParams,
    blend: float,
) -> np.ndarray:
    """(n, 3) float64 linear RGB of points with biomes (n,) (``biome_indices``): a table
    biome's bands blended across its borders (``biome_colors``), rock's bands by
    altitude over [low, high]; ocean rows are left 0 (the palette colours the seabed)."""
    out = np.zeros((len(altitude), 3))
    table = np.flatnonzero(biome < len(params.biomes))
    if table.size:
        out[table] = biome_colors(
            temperature[table], moisture[table], altitude[table], low, high, params, blend
        )
    rock = np.flatnonzero(biome == len(params.biomes))
    if rock.size:
        out[rock] = color_by_altitude(altitude[rock], low, high, params.rock)
    return out


def slope_cosines(positions: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(n,) cos of the angle between normals (n, 3) and the radial up of positions (n, 3)."""
    from ..geometry.mesh import normalize
    from ..geometry.vectors import dot

    return dot(normalize(np.asarray(positions, np.float64)), np.asarray(normals, np.float64))


def steep(cosines: np.ndarray, rock_slope: float) -> np.ndarray:
    """Where the ground is steeper than ``rock_slope`` degrees (cos below its cosine)."""
    return cosines < float(fmath.cos(np.radians(rock_slope)))
