"""The maps writer (``output.maps``): height, normal and colour images of the surface.

Every pixel is sampled from the scene's ``SurfaceMaps`` functions at its own
direction (``geometry.projection``), never from the mesh, so the maps are as
sharp at any size as the height function and meet without a seam across the
longitude wrap and the cube edges (both sides of an edge sample one function).

- height: 16-bit grey, round(65535 (altitude - low) / (high - low)), low and high
  the height function's bounds; both in the PNG's tEXt chunks
  (``planetbake:min_altitude``, ``planetbake:max_altitude``) and in the manifest.
- normal: the object-space unit normal of the displaced surface, by central
  differences of the surface points of the pixel's four neighbours (a one-pixel
  halo past the image's edges: the wrap, across the pole, into the next face), so
  one altitude per pixel serves every kind; stored as round(255 (n / 2 + 0.5)).
- color: the palette's colour at the pixel's altitude, 8-bit sRGB.
- biome: with a climate, the biome index of LOD0's face the pixel's direction falls
  in, 8-bit grey (the names in the manifest).

Where the bake made more of the surface than the height function (erosion, rivers,
a climate: ``SurfaceMaps.mesh``), each pixel is located on LOD0's faces
(``geometry.icosphere.locate``) and takes, by its direction's barycentric weights on
the face's unit corners, the altitude the bake added at the corners (so a pixel at a
vertex's direction holds that vertex's altitude) and, with a climate, the corners'
colours: the maps show what the planet shows.

The images are made band by band (BAND_PIXELS pixels of float64 work at a time)
into streamed PNGs (``images.PngWriter``): memory holds a band and the
compressed files, never a raw image. One pass serves every kind asked for.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from ..color import linear_to_srgb8
from ..formats import MAP_KINDS, PROJECTIONS, map_files
from ..geometry.icosphere import locate_weights
from ..geometry.projection import cube_dirs, equirect_dirs
from ..geometry.vectors import dot, norm
from ..images import PngWriter
from ..parts import Parts
from ..scene import Scene, SurfaceMaps
from . import register

# Each kind's PNG row filter and zlib level (fixed: the bytes depend on them), measured
# on rows of the default terrain at 4096 x 2048. Filter Sub (each byte less its left
# neighbour's) where neighbours are alike: 30 to 50 % fewer bytes for height and
# normal maps than filter 0; none for the colour map's flat bands. Levels: zlib's
# level 1 packs the height map as tightly as level 6 at twice the speed (0.709 against
# 0.701 of the raw rows, 22 against 11 MB/s) and the colour map within 6 % at 2.5
# times; the normal map at level 3 is 6 % over level 6 at 3.4 times the speed.
ENCODING: dict[str, tuple[int, int]] = {
    "height": (1, 1),
    "normal": (1, 3),
    "color": (0, 1),
    "biome": (0, 1),
}
# Pixels sampled at once: about 300 bytes of float64 work each (directions, surface
# points, differences, normals, the noise kernels' scratch), some 80 MiB a band.
BAND_PIXELS = 1 << 18

TEXT_MIN, TEXT_MAX = "planetbake:min_altitude", "planetbake:max_altitude"


def image_size(projection: str, size: int) -> tuple[int, int]:
    """(width, height) of one image of ``projection`` at ``size``."""
    return size, size // PROJECTIONS[projection].aspect


def directions(
    projection: str, face: str, size: int, row0: int, row1: int, halo: int = 0
) -> np.ndarray:
    """Unit directions (rows + 2 halo, width + 2 halo, 3) float64 of rows row0 .. row1 - 1
    of one image, with ``halo`` more pixels on every side (past the edge: the wrap, the
    pole, the next face)."""
    width, height = image_size(projection, size)
    if projection == "equirect":
        return equirect_dirs(width, height, row0 - halo, row1 + halo, -halo, width + halo)
    return cube_dirs(face, size, row0 - halo, row1 + halo, -halo, width + halo)


def quantise_height(altitude: np.ndarray, low: float, high: float) -> np.ndarray:
    """uint16 of altitudes: 0 at ``low``, 65535 at ``high``, rounded, clipped."""
    t = (np.asarray(altitude, dtype=np.float64) - low) / (high - low)
    return np.round(np.clip(t, 0.0, 1.0) * 65535.0).astype(np.uint16)


def grid_normals(points: np.ndarray) -> np.ndarray:
    """Unit outward normals (r, w, 3) float64 of the surface points (r + 2, w + 2, 3) of
    a pixel grid with its one-pixel halo: unit((P[i+1] - P[i-1]) x (P[j-1] - P[j+1])),
    central differences across each pixel, turned outward (a star-shaped surface's
    normal always has a positive radial part; a cube face, seen from the centre, is
    the mirror of an equirect image's east and north)."""
    du = points[1:-1, 2:] - points[1:-1, :-2]
    dv = points[:-2, 1:-1] - points[2:, 1:-1]
    n = np.cross(du, dv)
    n /= norm(n)[..., None]
    outward = dot(n, points[1:-1, 1:-1]) >= 0.0
    return np.where(outward[..., None], n, -n)


def encode_normals(n: np.ndarray) -> np.ndarray:
    """uint8 (..., 3) of unit normals: round(255 (n / 2 + 0.5))."""
    return np.round((np.clip(n, -1.0, 1.0) * 0.5 + 0.5) * 255.0).astype(np.uint8)


@dataclass(frozen=True, eq=False)
class Band:
    """One band of an image as the samplers see it: ``dirs`` (r + 2 halo, w + 2 halo, 3)
    unit directions, ``alt`` their altitudes, ``halo`` the pixels past each edge; with
    ``maps.mesh``, ``face`` (r + 2 halo, w + 2 halo) int64 the LOD0 face of each
    direction and ``weights`` (..., 3) its barycentric weights, else None."""

    maps: SurfaceMaps
    dirs: np.ndarray
    alt: np.ndarray
    halo: int
    face: np.ndarray | None = None
    weights: np.ndarray | None = None

    def inside(self, a: np.ndarray) -> np.ndarray:
        """The band's own pixels (r, w, ...) of an array over the halo'd band."""
        k = self.halo
        return a[k : a.shape[0] - k, k : a.shape[1] - k]

    @property
    def inner(self) -> np.ndarray:
        """The altitudes (r, w) of the band's own pixels."""
        return self.inside(self.alt)


def _blend(weights: np.ndarray, values: np.ndarray) -> np.ndarray:
    """sum_k weights[:, k] values[:, k], summed in corner order: (n,) or (n, c)."""
    if values.ndim == 3:
        weights = weights[:, :, None]
    return (weights[:, 0] * values[:, 0] + weights[:, 1] * values[:, 1]) + weights[:, 2] * values[
        :, 2
    ]


def _height(band: Band) -> np.ndarray:
    return quantise_height(band.inner, band.maps.low, band.maps.high)


def _normal(band: Band) -> np.ndarray:
    return encode_normals(grid_normals(band.dirs * band.alt[..., None]))


def _color(band: Band) -> np.ndarray:
    inner = band.inner
    mesh = band.maps.mesh
    if mesh is None or mesh.colors is None:
        return srgb8(band.maps.color(inner.reshape(-1)).reshape(*inner.shape, 3))
    assert band.face is not None and band.weights is not None
    face = band.inside(band.face).reshape(-1)
    rgb = _blend(band.inside(band.weights).reshape(-1, 3), mesh.colors[face])
    return srgb8(rgb.reshape(*inner.shape, 3))


def _biome(band: Band) -> np.ndarray:
    mesh = band.maps.mesh
    assert mesh is not None and mesh.biome is not None and band.face is not None
    return mesh.biome[band.inside(band.face)]


# Each kind of formats.MAP_KINDS: its pixels of a band, (r, w) or (r, w, 3).
SAMPLERS: dict[str, Callable[[Band], np.ndarray]] = {
    "height": _height,
    "normal": _normal,
    "color": _color,
    "biome": _biome,
}
HALO = {"normal": 1}  # pixels past the edges a kind needs (central differences)


def sample(maps: SurfaceMaps, dirs: np.ndarray, halo: int) -> dict[str, np.ndarray]:
    """Each kind of ``maps.kinds`` over a band of directions (r + 2 halo, w + 2 halo, 3):
    height (r, w) uint16, normal and color (r, w, 3) uint8. The altitude is evaluated
    once per direction for every kind (the halo only where normals need it)."""
    flat = dirs.reshape(-1, 3)
    alt = maps.altitude(flat)
    face = weights = None
    mesh = maps.mesh
    if mesh is not None:
        located, weights = locate_weights(flat, mesh.level)
        if mesh.delta is not None:
            alt = alt + _blend(weights, mesh.delta[mesh.faces[located]])
        face, weights = located.reshape(dirs.shape[:2]), weights.reshape(*dirs.shape[:2], 3)
    band = Band(maps, dirs, alt.reshape(dirs.shape[:2]), halo, face, weights)
    return {kind: SAMPLERS[kind](band) for kind in maps.kinds}


@cache
def srgb8_edges() -> np.ndarray:
    """(255,) float64: where each sRGB code 1 .. 255 starts, the least linear value that
    ``color.linear_to_srgb8`` gives it (bisected on that function itself, to adjacent
    doubles), so that counting the edges at or below a value is its code."""
    code = np.arange(1, 256)
    lo, hi = np.zeros(255), np.ones(255)
    for _ in range(1100):  # halving to adjacent doubles, down to the smallest
        mid = lo + (hi - lo) * 0.5
        if np.array_equal(mid, lo) or np.array_equal(mid, hi):
            break
        up = linear_to_srgb8(mid) >= code
        hi, lo = np.where(up, mid, hi), np.where(up, lo, mid)
    return hi


def srgb8(linear: np.ndarray) -> np.ndarray:
    """``color.linear_to_srgb8`` of linear components (any shape), the same codes from a
    search among the 255 code edges instead of a power per component."""
    c = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.searchsorted(srgb8_edges(), c, side="right").astype(np.uint8)


def height_text(maps: SurfaceMaps) -> list[tuple[str, str]]:
    """The height map's tEXt chunks: the altitudes of 0 and 65535 (shortest repr)."""
    return [(TEXT_MIN, repr(float(maps.low))), (TEXT_MAX, repr(float(maps.high)))]


def write_maps(maps: SurfaceMaps) -> dict[str, Parts]:
    """Every map file (``formats.map_files`` of each kind), by relative path."""
    projection = PROJECTIONS[maps.projection]
    width, height = image_size(maps.projection, maps.size)
    halo = max(HALO.get(kind, 0) for kind in maps.kinds)
    rows = max(1, BAND_PIXELS // width)
    files: dict[str, Parts] = {}
    for f, face in enumerate(projection.faces):
        writers = {
            kind: PngWriter(
                width,
                height,
                MAP_KINDS[kind].channels,
                MAP_KINDS[kind].bit_depth,
                text=height_text(maps) if kind == "height" else (),
                filter_type=ENCODING[kind][0],
                level=ENCODING[kind][1],
            )
            for kind in maps.kinds
        }
        for row0 in range(0, height, rows):
            row1 = min(height, row0 + rows)
            dirs = directions(maps.projection, face, maps.size, row0, row1, halo)
            for kind, values in sample(maps, dirs, halo).items():
                writers[kind].add(values)
        for kind, writer in writers.items():
            files[map_files(kind, maps.projection)[f]] = Parts(writer.finish())
    return dict(sorted(files.items()))


def record(maps: SurfaceMaps) -> dict:
    """The manifest's ``maps`` entry: projection, size, kinds, files, the height map's
    encoding (the altitudes of 0 and 65535) and, for cube maps, the face order."""
    width, height = image_size(maps.projection, maps.size)
    return {
        "projection": maps.projection,
        "width": width,
        "height": height,
        "kinds": list(maps.kinds),
        "faces": [f for f in PROJECTIONS[maps.projection].faces if f],
        "files": [name for kind in maps.kinds for name in map_files(kind, maps.projection)],
        "min_altitude": float(maps.low),
        "max_altitude": float(maps.high),
        **({"biomes": list(maps.mesh.names)} if "biome" in maps.kinds and maps.mesh else {}),
    }


def _parts(scene: Scene, stem: str) -> dict[str, Parts]:
    del stem  # the files are named by kind and face (formats.map_files)
    if scene.maps is None:
        return {}
    return write_maps(scene.maps)


def _bytes(scene: Scene, stem: str) -> dict[str, bytes]:
    return {name: bytes(data) for name, data in _parts(scene, stem).items()}


register("maps", _bytes, parts=_parts)
