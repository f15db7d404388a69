"""Memory estimates that guard ``--lod`` before anything is allocated."""

from __future__ import annotations

import os

from .errors import ResourceError
from .preset.model import Preset

# Peak resident memory of `planetbake build --lod N` (the default preset: glb and
# usdc, LOD files) in a fresh process, measured by `benchmarks/run.py
# --memory-levels 6 7 8 9 10` for N = 6..10: 333, 472, 1035, 3278, 12216 MiB
# (December 2026). A straight line fits them within 0.2 %: 287 MiB of imports
# (numpy, pydantic, usd-core, numba with LLVM and the loaded kernels) and 598
# bytes per face of the finest LOD; the coarser LODs and the ocean are inside
# the per-face term. Both rounded up a little, so the guard errs on the safe side.
BYTES_PER_FACE = 600
BASE_BYTES = 300 * 2**20


def estimate_peak_bytes(preset: Preset) -> int:
    """Estimated peak resident memory of baking and writing ``preset``, in bytes."""
    finest = 20 * 4 ** preset.planet.lods[0]
    return int(BASE_BYTES + BYTES_PER_FACE * finest)


def available_bytes() -> int:
    """Memory the machine can give a new process (MemAvailable), in bytes."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def format_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} TiB"


def check_memory(preset: Preset) -> None:
    """ResourceError if the estimated peak exceeds the available memory."""
    need = estimate_peak_bytes(preset)
    have = available_bytes()
    if need > have:
        raise ResourceError(
            f"LOD level {preset.planet.lods[0]} needs about {format_bytes(need)} of memory, "
            f"this machine has {format_bytes(have)} available; choose a lower --lod"
        )
