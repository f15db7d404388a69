"""planetbake benchmarks, beside the peer libraries, in one process with fixed seeds.

What is measured (wall-clock time.perf_counter, best of N repeats: N = 3 below
level 8, N = 1 from level 8 on; nothing here asserts a time):

1. Per LOD level (default 5, 6, 7, 8): the icosphere vertices and faces, and
   the seconds of each stage of a one-level bake of the default preset:
   subdivision  ``icosphere_levels([level])``
   noise        ``terrain.height.heights`` with the default ``Preset().terrain``
   shading      ``pipeline.planet_mesh`` (displacement, palette, flat shading)
   writing      ``writers.write("glb", scene, "planet")`` on the scene that
                ``planetbake.bake`` makes for ``planet.lods = (level,)``
                (the default ocean sphere, level 5, is part of that scene).
2. Noise throughput, samples per second, on the same 1,000,000 random points
   (float64, ``numpy.random.default_rng(0)``, uniform in [-50, 50]^3):
   ``planetbake.noise.perlin3``, pyfastnoiselite's Perlin (frequency 1, one
   octave, fed the points as a (3, n) float32 array, converted outside the
   timing) and the ``noise`` package's scalar ``pnoise3`` called in a Python
   loop over the first 100,000 points. Ratios are planetbake / peer (> 1 means
   planetbake is faster).
3. Icosphere construction, ``icosphere_levels([n])`` beside
   ``trimesh.creation.icosphere(subdivisions=n)`` (default n = 6..9); the ratio
   is trimesh / planetbake (> 1 means planetbake is faster).

Results go to benchmarks/results/latest.json (keys sorted, with machine
information); a Markdown block for the README is printed last, under
'## README table'.

Usage: ``.venv/bin/python benchmarks/run.py [--quick] [--levels 5 6 7 8] [--ico-levels 6 7 8 9]``
"""

from __future__ import annotations

import argparse
import datetime
import functools
import gc
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from noise import pnoise3
from pyfastnoiselite.pyfastnoiselite import FastNoiseLite, NoiseType

import planetbake
from planetbake.geometry.icosphere import MAX_LEVEL, icosphere_levels
from planetbake.noise import perlin3
from planetbake.pipeline import bake, planet_mesh
from planetbake.preset import Preset
from planetbake.rng import permutation
from planetbake.terrain.height import altitudes, heights
from planetbake.writers import write

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "latest.json"

DEFAULT_LEVELS = (5, 6, 7, 8)
QUICK_LEVELS = (4, 5, 6)
DEFAULT_ICO_LEVELS = (6, 7, 8, 9)

NOISE_POINTS = 1_000_000
SCALAR_POINTS = 100_000  # pnoise3 is scalar: a Python loop over a subset
POINT_SPREAD = 50.0  # points uniform in [-POINT_SPREAD, POINT_SPREAD]^3
POINTS_SEED = 0  # numpy default_rng seed of the points
NOISE_SEED = 1  # planetbake permutation seed and FastNoiseLite seed
NOISE_REPEATS = 3


# --------------------------------------------------------------------------- timing


def repeats_for(level: int) -> int:
    """Best of 3 for the small levels, a single run from level 8 on."""
    return 1 if level >= 8 else 3


def best_of(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """The shortest wall time of ``repeats`` calls of ``fn`` and the last result."""
    best = math.inf
    result = None
    for _ in range(repeats):
        result = None  # drop the previous result before the next run
        gc.collect()
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


# --------------------------------------------------------------------------- benchmarks


def lod_preset(level: int) -> Preset:
    """The default preset with a single planet LOD at ``level``."""
    return Preset.model_validate({"planet": {"lods": [level]}})


def bench_lod(level: int) -> dict:
    """Seconds per bake stage for a one-level planet at subdivision ``level``."""
    repeats = repeats_for(level)
    preset = lod_preset(level)
    terrain = Preset().terrain

    t_sub, spheres = best_of(functools.partial(icosphere_levels, [level]), repeats)
    sphere = spheres[level]
    t_noise, h = best_of(functools.partial(heights, sphere.vertices, terrain, preset.seed), repeats)
    altitude = altitudes(h, preset.planet.radius, terrain)
    t_shade, mesh = best_of(functools.partial(planet_mesh, sphere, altitude, preset), repeats)
    scene = bake(preset)
    t_write, files = best_of(functools.partial(write, "glb", scene, "planet"), repeats)

    return {
        "level": level,
        "vertices": int(sphere.vertices.shape[0]),
        "faces": int(sphere.faces.shape[0]),
        "mesh_vertices": mesh.vertex_count,  # flat shading unshares the corners
        "glb_bytes": len(files["planet.glb"]),
        "repeats": repeats,
        "seconds": {
            "subdivision": t_sub,
            "noise": t_noise,
            "shading": t_shade,
            "writing": t_write,
        },
    }


def noise_points(n: int = NOISE_POINTS) -> np.ndarray:
    """(n, 3) float64 points, uniform in [-POINT_SPREAD, POINT_SPREAD]^3, fixed seed."""
    rng = np.random.default_rng(POINTS_SEED)
    return rng.uniform(-POINT_SPREAD, POINT_SPREAD, size=(n, 3))


def _throughput(samples: int, seconds: float, values: Sequence[float] | np.ndarray) -> dict:
    arr = np.asarray(values, dtype=np.float64)
    return {
        "samples": samples,
        "seconds": seconds,
        "samples_per_second": samples / seconds,
        "max_abs": float(np.abs(arr).max()),  # sanity: every one is single-octave noise
    }


def bench_noise(points: np.ndarray, scalar_points: int = SCALAR_POINTS) -> dict:
    """Single-octave 3D Perlin noise throughput of planetbake and its peers."""
    n = points.shape[0]

    perm = permutation(NOISE_SEED, "bench")
    t, values = best_of(functools.partial(perlin3, points, perm), NOISE_REPEATS)
    ours = _throughput(n, t, values)

    fnl = FastNoiseLite(seed=NOISE_SEED)
    fnl.noise_type = NoiseType.NoiseType_Perlin
    fnl.frequency = 1.0
    coords = np.ascontiguousarray(points.T, dtype=np.float32)  # (3, n), its input type
    t, values = best_of(functools.partial(fnl.gen_from_coords, coords), NOISE_REPEATS)
    fast = _throughput(n, t, values)

    subset = points[:scalar_points].tolist()

    def scalar_loop() -> list[float]:
        return [pnoise3(x, y, z) for x, y, z in subset]

    t, values = best_of(scalar_loop, NOISE_REPEATS)
    scalar = _throughput(len(subset), t, values)

    for peer in (fast, scalar):
        peer["ratio_planetbake_over_peer"] = ours["samples_per_second"] / peer["samples_per_second"]
    return {
        "planetbake_perlin3": ours,
        "pyfastnoiselite_perlin": fast,
        "noise_pnoise3_loop": scalar,
    }


def bench_icosphere(level: int) -> dict:
    """icosphere_levels([level]) beside trimesh.creation.icosphere(subdivisions=level)."""
    repeats = repeats_for(level)
    t_ours, spheres = best_of(functools.partial(icosphere_levels, [level]), repeats)
    t_peer, mesh = best_of(
        functools.partial(trimesh.creation.icosphere, subdivisions=level), repeats
    )
    return {
        "level": level,
        "repeats": repeats,
        "planetbake_seconds": t_ours,
        "trimesh_seconds": t_peer,
        "ratio_trimesh_over_planetbake": t_peer / t_ours,
        "planetbake_counts": [int(len(spheres[level].vertices)), int(len(spheres[level].faces))],
        "trimesh_counts": [int(len(mesh.vertices)), int(len(mesh.faces))],
    }


# --------------------------------------------------------------------------- reporting


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def _git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=HERE,
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip() or None


def machine_info() -> dict:
    """Where the figures were measured."""
    return {
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_model": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "date": datetime.date.today().isoformat(),
    }


def versions() -> dict:
    return {
        "planetbake": planetbake.__version__,
        "git_commit": _git_commit(),
        "trimesh": trimesh.__version__,
        "pyfastnoiselite": metadata.version("pyfastnoiselite"),
        "noise": metadata.version("noise"),
    }


def text_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A plain table, columns right-aligned except the first."""
    widths = [max(len(str(c)) for c in col) for col in zip(headers, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        first, *rest = (str(c) for c in cells)
        parts = [first.ljust(widths[0])] + [
            c.rjust(w) for c, w in zip(rest, widths[1:], strict=True)
        ]
        return "  ".join(parts).rstrip()

    return "\n".join([line(headers), "  ".join("-" * w for w in widths)] + [line(r) for r in rows])


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub Markdown table, numeric columns right-aligned."""
    align = ["---"] + ["---:"] * (len(headers) - 1)
    lines = ["| " + " | ".join(headers) + " |", "| " + " | ".join(align) + " |"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _si(x: float) -> str:
    """Samples per second, as 12.3 M/s."""
    return f"{x / 1e6:.2f} M/s"


def lod_rows(lods: list[dict]) -> tuple[list[str], list[list[str]]]:
    headers = [
        "level",
        "vertices",
        "faces",
        "subdivide s",
        "noise s",
        "shade s",
        "write s",
        "glb MiB",
    ]
    rows = [
        [
            str(r["level"]),
            f"{r['vertices']:,}",
            f"{r['faces']:,}",
            *(f"{r['seconds'][k]:.4f}" for k in ("subdivision", "noise", "shading", "writing")),
            f"{r['glb_bytes'] / 2**20:.1f}",
        ]
        for r in lods
    ]
    return headers, rows


NOISE_LABELS = {
    "planetbake_perlin3": "planetbake perlin3 (numpy, float64)",
    "pyfastnoiselite_perlin": "pyfastnoiselite Perlin (C++, float32)",
    "noise_pnoise3_loop": "noise pnoise3 (C, Python loop)",
}


def noise_rows(noise: dict) -> tuple[list[str], list[list[str]]]:
    headers = ["noise, 1 octave", "points", "samples/s", "planetbake / peer"]
    rows = []
    for key, label in NOISE_LABELS.items():
        r = noise[key]
        ratio = r.get("ratio_planetbake_over_peer")
        rows.append(
            [
                label,
                f"{r['samples']:,}",
                _si(r["samples_per_second"]),
                "-" if ratio is None else f"{ratio:.2f}",
            ]
        )
    return headers, rows


def ico_rows(ico: list[dict]) -> tuple[list[str], list[list[str]]]:
    headers = ["icosphere level", "faces", "planetbake s", "trimesh s", "trimesh / planetbake"]
    rows = [
        [
            str(r["level"]),
            f"{r['planetbake_counts'][1]:,}",
            f"{r['planetbake_seconds']:.4f}",
            f"{r['trimesh_seconds']:.4f}",
            f"{r['ratio_trimesh_over_planetbake']:.2f}",
        ]
        for r in ico
    ]
    return headers, rows


def readme_block(results: dict) -> str:
    m = results["machine"]
    cpu = m["cpu_model"] or m["processor"] or m["machine"]
    note = (
        f"Measured {m['date']} on {cpu} ({m['cpu_count']} CPUs), Python {m['python']}, "
        f"numpy {m['numpy']}; best of 3 (1 from level 8), `make bench`."
    )
    tables = [
        markdown_table(*lod_rows(results["lod"])),
        markdown_table(*noise_rows(results["noise"])),
        markdown_table(*ico_rows(results["icosphere"])),
    ]
    return "\n\n".join([note, *tables])


def save(results: dict, path: Path) -> None:
    """Write ``results`` as sorted JSON, through a temporary file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, path)


# --------------------------------------------------------------------------- main


def _levels(values: Sequence[int], flag: str, parser: argparse.ArgumentParser) -> list[int]:
    out = sorted(set(values))
    if not out or out[0] < 0 or out[-1] > MAX_LEVEL:
        parser.error(f"{flag}: levels must lie in 0..{MAX_LEVEL}")
    return out


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--levels", type=int, nargs="+", help="LOD levels of the stage table (default 5 6 7 8)"
    )
    parser.add_argument(
        "--ico-levels",
        type=int,
        nargs="+",
        help="levels of the trimesh comparison (default 6 7 8 9, or --levels if given)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="levels 4 5 6 everywhere (a smoke run of seconds)"
    )
    parser.add_argument(
        "--output", type=Path, default=RESULTS, help=f"JSON file (default {RESULTS})"
    )
    args = parser.parse_args(argv)
    explicit = args.quick or args.levels is not None
    base = QUICK_LEVELS if args.quick else DEFAULT_LEVELS
    args.levels = _levels(args.levels or base, "--levels", parser)
    if args.ico_levels is None:
        args.ico_levels = args.levels if explicit else list(DEFAULT_ICO_LEVELS)
    args.ico_levels = _levels(args.ico_levels, "--ico-levels", parser)
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    t_start = time.perf_counter()
    results: dict = {
        "machine": machine_info(),
        "versions": versions(),
        "config": {
            "levels": args.levels,
            "ico_levels": args.ico_levels,
            "noise_points": NOISE_POINTS,
            "scalar_points": SCALAR_POINTS,
            "point_spread": POINT_SPREAD,
            "points_seed": POINTS_SEED,
            "noise_seed": NOISE_SEED,
            "preset_seed": Preset().seed,
            "timer": "time.perf_counter, best of 3 (1 from level 8)",
        },
    }

    print("== bake stages per LOD level (default preset, one LOD, glb) ==", flush=True)
    results["lod"] = [bench_lod(level) for level in args.levels]
    print(text_table(*lod_rows(results["lod"])), end="\n\n", flush=True)

    print(f"== noise throughput ({NOISE_POINTS:,} points in [-50, 50]^3) ==", flush=True)
    results["noise"] = bench_noise(noise_points())
    print(text_table(*noise_rows(results["noise"])), end="\n\n", flush=True)

    print("== icosphere construction beside trimesh ==", flush=True)
    results["icosphere"] = [bench_icosphere(level) for level in args.ico_levels]
    print(text_table(*ico_rows(results["icosphere"])), end="\n\n", flush=True)

    results["total_seconds"] = time.perf_counter() - t_start
    save(results, args.output)
    print(f"results: {args.output} ({results['total_seconds']:.1f} s in all)\n")
    print("## README table\n")
    print(readme_block(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
