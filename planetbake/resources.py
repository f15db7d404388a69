"""Memory estimates that guard a bake before anything is allocated.

``check_memory`` compares the estimated peak of every stage the bake will run
(the planet's LODs, the ocean, the albedo bake, the preview after
``build --preview``, turntable frames) with every limit that can end the
process: the machine's available memory (psutil's, on every platform), on
Linux the container's cgroup limit (v2 ``memory.max``, v1
``memory.limit_in_bytes``, less what the group already uses), and where the
platform has them the process's own ``RLIMIT_AS`` / ``RLIMIT_DATA`` (``ulimit
-v`` / ``ulimit -d``; Windows has none). A bake that does not fit is refused with exit status 2 rather
than dying half-way with MemoryError or the OOM killer.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import ResourceError
from .formats import MAP_KINDS, PROJECTIONS
from .images import image_size

if TYPE_CHECKING:  # a type only: preview's guard (check_need) loads no preset model
    from .preset.model import Preset

MiB = 1 << 20

# Peak resident memory of `planetbake build --lod N` (the default preset: glb and
# usdc, LOD files) in a fresh process, measured by `benchmarks/run.py
# --memory-levels 6 7 8 9 10` for N = 6..10: 333, 472, 1035, 3278, 12216 MiB
# (December 2026). A straight line fits them within 0.2 %: 287 MiB of imports
# (numpy, pydantic, usd-core, numba with LLVM and the loaded kernels) and 598
# bytes per face of the finest LOD; the coarser LODs and the default ocean are
# inside the per-face term. Both rounded up a little, so the guard errs on the safe side.
# Measured with the numba kernels; the C kernels (planetbake/_native) leave numba and
# LLVM unimported, about 100 MiB less, which the guard still counts (the safe side).
BYTES_PER_FACE = 600
BASE_BYTES = 300 * MiB
# The ocean sphere: level 8 added 176 MiB, level 9 576 MiB to a `--lod 4` bake
# (1.3 M and 5.2 M faces), 110 to 134 bytes per face.
OCEAN_BYTES_PER_FACE = 140
# The albedo bake: float64 image, coverage, dilation sums and the PNG rows.
# Over the same bake without it, size 1024 added 343 MiB at LOD 4 and 332 MiB
# at LOD 6 (5k and 82k faces unwrapped: the face count hardly shows), sizes
# 2048 and 3072 added 514 and 1224 MiB: 135 bytes per texel beyond 4 M texels,
# about 200 MiB below that. The per-face term (xatlas's buffers) is a safe-side
# allowance, not a measured figure.
ALBEDO_BASE_BYTES = 200 * MiB
ALBEDO_BYTES_PER_TEXEL = 140
ALBEDO_BYTES_PER_FACE = 400
# The colliders stage (output.colliders): its samples of the LOD0 surface and the
# proxy's planes, float64. `--lod 8` peaked at 1070 MiB with it against 928 MiB
# without (1.3 M faces): 111 bytes per face of the finest LOD.
COLLIDER_BYTES_PER_FACE = 120
# The climate (climate:): the finest level's graph, the ocean distances, temperature
# and moisture, and per LOD the face climates and biomes. tracemalloc over the climate
# and shade stages at LOD 7 (0.3 M faces) peaked 57 bytes per face above the same
# stages without it; the Dijkstra's C heap adds 17 bytes per vertex (9 per face).
CLIMATE_BYTES_PER_FACE = 80
# Erosion (erosion:): the finest level's graph with its edge lengths and areas, one
# flood's levels, parents, order and receivers, the accumulation. tracemalloc over the
# stage peaked at 105 bytes per face at LOD 7 and 104 at LOD 8; the flood's C heap, pit
# queue and marks add 17 bytes per vertex (9 per face). Work is capped by the preset
# (at most 64 steps and 64 sweeps).
EROSION_BYTES_PER_FACE = 120
# Rivers and lakes (rivers:): the graph again, up to three floods (one more with carve),
# the lakes' components, the sections' altitudes and widths, the ribbons and the lake
# surfaces. tracemalloc over the stage peaked at 135 bytes per face at LOD 7, plus the
# flood's C queues (9 per face).
RIVERS_BYTES_PER_FACE = 150
# The maps (output.maps): a band of float64 work (writers.maps.BAND_PIXELS = 2^18
# pixels, about 300 bytes each: directions, tangent points, altitudes, normals, the
# noise kernels' scratch) and every map file compressed, kept until the bake folder
# writes it: counted at its raw size (the safe side: zlib grows no image by more
# than a few bytes per 16 KiB). Measured (benchmarks/maps.py, December 2026): all
# three kinds at 16384 x 8192 peaked at 638 MiB for the whole process (--lod 4, rows
# unfiltered then: 506 MB of compressed files) against 1,120 MiB counted here; at
# 4096 x 2048 beside a level-8 planet, 316 MiB.
MAPS_BAND_BYTES = 96 * MiB
# With erosion, rivers or a climate each band also locates its pixels on LOD0's faces
# (face ids, barycentric weights, the corners gathered: about 200 bytes a pixel more);
# measured: 4096 x 2048 beside a level-5 planet with a climate and erosion peaked 31 MiB
# over the same maps without (182 against 151 MiB).
MAPS_MESH_BAND_BYTES = 56 * MiB
# The hex tiles (output.tiles): the tiling (centres, rings, corners), the height
# function at every centre and corner, the mesh (thick: 13 vertices and 18 triangles a
# hexagon, in float64 and int64 before their float32 and uint32 copies), tiles.json's
# text and tiles.glb's views, kept until the bake folder writes them. Measured (build,
# peak RSS, December 2026): level 7 thick, 163,842 tiles, 450 to 473 MiB over the same
# bake without tiles (about 3 KB a tile), 557 MiB with tiles.usdc too (3.5 KB); flat
# 440 MiB. Counted with some room: 4 KB.
TILES_BYTES_PER_TILE = 4096
# A terrain map layer (kind: map): its uint16 samples, and Pillow's decoded image
# beside them while they are copied: 4 bytes a pixel.
MAP_LAYER_BYTES_PER_PIXEL = 4
# A preview render after the bake: the GL context (Mesa llvmpipe, its threads)
# and the scene read back from the files, and per pixel the multisampled
# colour, depth and read-back buffers. `build --preview` peaked at 1096 MiB at
# LOD 4 and 1192 MiB at LOD 7 (0.3 M faces), against 294 and 472 MiB without.
PREVIEW_BASE_BYTES = 800 * MiB
PREVIEW_BYTES_PER_FACE = 300
PREVIEW_BYTES_PER_PIXEL = 64
# Address space beyond resident memory: thread stacks, a malloc arena per
# thread (numba's pool has one per core), LLVM's and llvmpipe's reservations;
# what RLIMIT_AS and RLIMIT_DATA limit. On 2 cores `--lod 4` peaked at 1.8 GiB
# of address space for 0.3 GiB resident, 2.9 GiB for 1.1 GiB with --preview.
VIRTUAL_EXTRA_BYTES = 1856 * MiB
VIRTUAL_EXTRA_PER_CPU = 72 * MiB  # an 8 MiB stack and a 64 MiB malloc arena


def virtual_extra_bytes() -> int:
    """Address space a bake reserves beyond its resident memory, in bytes."""
    return VIRTUAL_EXTRA_BYTES + VIRTUAL_EXTRA_PER_CPU * max(0, (os.cpu_count() or 1) - 2)


UNLIMITED = 1 << 60  # cgroup files say "max" or a page-rounded 2^63


@dataclass(frozen=True)
class Limit:
    """One ceiling on the process's memory: what it is called, bytes it allows,
    and the extra the estimate needs when compared with it (address space)."""

    name: str
    bytes: int
    extra: int = 0


def faces(level: int) -> int:
    """Faces of an icosphere of subdivision ``level``."""
    return 20 * 4**level


def estimate_stages(
    preset: Preset, *, preview: bool = False, preview_pixels: int = 512 * 512
) -> dict[str, int]:
    """Estimated peak bytes by stage: 'planet' (imports, LODs, decorations,
    colliders, writing, terrain map layers), 'ocean', 'albedo', 'maps', 'tiles', and 'preview' when ``preview``. The bake's
    stages stay in memory together; the preview runs after the bake's memory is freed."""
    finest = faces(preset.planet.lods[0])
    per_face = BYTES_PER_FACE + (COLLIDER_BYTES_PER_FACE if preset.output.colliders else 0)
    if preset.section("climate") is not None:
        per_face += CLIMATE_BYTES_PER_FACE
    if preset.section("erosion") is not None:
        per_face += EROSION_BYTES_PER_FACE
    if preset.section("rivers") is not None:
        per_face += RIVERS_BYTES_PER_FACE
    stages = {"planet": BASE_BYTES + per_face * finest}
    if preset.ocean.enabled:
        stages["ocean"] = OCEAN_BYTES_PER_FACE * faces(preset.ocean.level)
    if preset.albedo.enabled:
        level = preset.planet.lods[min(preset.albedo.lod, len(preset.planet.lods) - 1)]
        texels = preset.albedo.size**2
        stages["albedo"] = (
            ALBEDO_BASE_BYTES
            + ALBEDO_BYTES_PER_TEXEL * texels
            + ALBEDO_BYTES_PER_FACE * faces(level)
        )
    images = preset.textures
    for layer in preset.terrain.layers:
        found = image_size(images.get(layer.path, b"")) if layer.path else None
        if found is not None:
            stages["planet"] += MAP_LAYER_BYTES_PER_PIXEL * found[1] * found[2]
    maps = preset.output.maps
    if maps is not None:
        stages["maps"] = maps_memory(maps.kinds, maps.projection, maps.size)
        if any(preset.section(key) is not None for key in ("climate", "erosion", "rivers")):
            stages["maps"] += MAPS_MESH_BAND_BYTES  # the pixels located on LOD0
    tiles = preset.output.tiles
    if tiles is not None:
        stages["tiles"] = TILES_BYTES_PER_TILE * (10 * 4**tiles.level + 2)
    if preview:
        stages["preview"] = preview_memory(finest, preview_pixels)
    return stages


def maps_memory(kinds: tuple[str, ...], projection: str, size: int) -> int:
    """Estimated peak bytes of writing the maps of ``kinds`` at ``size``: one band of
    work and every file's raw size (what its compressed stream is held under)."""
    proj = PROJECTIONS[projection]
    pixels = size * (size // proj.aspect) * len(proj.faces)
    raw = sum(pixels * MAP_KINDS[k].channels * MAP_KINDS[k].bit_depth // 8 for k in kinds)
    return MAPS_BAND_BYTES + raw


def preview_memory(face_count: int, pixels: int, frames: int = 1) -> int:
    """Estimated peak bytes of rendering ``frames`` images of ``pixels`` each of a
    scene with ``face_count`` faces (encoded frames kept: at most 4 bytes a pixel)."""
    return int(
        BASE_BYTES
        + PREVIEW_BASE_BYTES
        + PREVIEW_BYTES_PER_FACE * face_count
        + PREVIEW_BYTES_PER_PIXEL * pixels
        + 4 * pixels * max(0, frames - 1)
    )


def estimate_peak_bytes(preset: Preset, *, preview: bool = False) -> int:
    """Estimated peak resident memory of baking and writing ``preset``, in bytes."""
    stages = estimate_stages(preset, preview=preview)
    bake = sum(v for k, v in stages.items() if k != "preview")
    return int(max(bake, stages.get("preview", 0)))


def available_bytes() -> int:
    """Memory the machine can give a new process, in bytes: psutil's available memory
    (Linux's MemAvailable, what macOS and Windows report as free for use)."""
    import psutil  # imported here: only a bake's guard asks

    return int(psutil.virtual_memory().available)


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except (OSError, ValueError):
        return None
    if text == "max":
        return None
    try:
        value = int(text)
    except ValueError:
        return None
    return None if value >= UNLIMITED else value


def cgroup_bytes(
    proc_cgroup: Path = Path("/proc/self/cgroup"), fs: Path = Path("/sys/fs/cgroup")
) -> int | None:
    """Bytes the process's memory cgroup still allows (its limit, or the lowest of
    its ancestors', less the group's usage), or None when nothing limits it.

    Reads cgroup v2 (``0::/path``: memory.max, memory.current) and v1
    (``N:memory:/path``: memory.limit_in_bytes, memory.usage_in_bytes).
    """
    try:
        lines = proc_cgroup.read_text().splitlines()
    except OSError:
        return None
    room: list[int] = []
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, rel = parts
        if controllers == "":
            base, limit_file, usage_file = fs, "memory.max", "memory.current"
        elif "memory" in controllers.split(","):
            base, limit_file, usage_file = (
                fs / "memory",
                "memory.limit_in_bytes",
                "memory.usage_in_bytes",
            )
        else:
            continue
        group = base / rel.lstrip("/")
        # The group's own limit and every ancestor's up to the mount point.
        for folder in (group, *group.parents):
            if not folder.is_relative_to(base):
                break
            limit = _read_int(folder / limit_file)
            if limit is not None:
                usage = _read_int(folder / usage_file) or 0
                room.append(max(0, limit - usage))
    return min(room) if room else None


def limits() -> list[Limit]:
    """Every ceiling on this process's memory, tightest not first."""
    found = [Limit("the machine's available memory", available_bytes())]
    group = cgroup_bytes()
    if group is not None:
        found.append(Limit("the container's memory limit (cgroup)", group))
    try:
        import resource  # POSIX only: Windows has no rlimits
    except ImportError:
        return found
    for name, which in (
        ("address-space limit (ulimit -v)", resource.RLIMIT_AS),
        ("data-segment limit (ulimit -d)", resource.RLIMIT_DATA),
    ):
        soft, _ = resource.getrlimit(which)
        if soft != resource.RLIM_INFINITY:
            found.append(Limit(f"the process's {name}", soft, virtual_extra_bytes()))
    return found


def format_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} TiB"


def check_need(need: int, what: str, advice: str) -> None:
    """ResourceError if ``need`` bytes (plus each limit's extra) exceed any limit."""
    for limit in limits():
        if need + limit.extra > limit.bytes:
            extra = f" (and {format_bytes(limit.extra)} of address space)" if limit.extra else ""
            raise ResourceError(
                f"{what} needs about {format_bytes(need)} of memory{extra}, "
                f"{limit.name} allows {format_bytes(limit.bytes)}; {advice}"
            )


def check_memory(preset: Preset, *, preview: bool = False) -> None:
    """ResourceError if the estimated peak exceeds what the process may use."""
    stages = estimate_stages(preset, preview=preview)
    need = estimate_peak_bytes(preset, preview=preview)
    parts = [f"{k} {format_bytes(v)}" for k, v in stages.items() if v >= 64 * MiB]
    what = f"LOD level {preset.planet.lods[0]}" + (
        f" ({', '.join(parts)})" if len(parts) > 1 else ""
    )
    advice = "choose a lower --lod"
    if "albedo" in stages and stages["albedo"] > stages["planet"]:
        advice = "choose a smaller albedo.size or a lower --lod"
    elif stages.get("ocean", 0) > stages["planet"]:
        advice = "choose a lower ocean.level or a lower --lod"
    elif stages.get("maps", 0) > stages["planet"]:
        advice = "choose a smaller output.maps.size or fewer kinds"
    elif stages.get("tiles", 0) > stages["planet"]:
        advice = "choose a lower output.tiles.level"
    check_need(need, what, advice)
