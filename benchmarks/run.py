"""planetbake benchmarks, beside the peer libraries, with fixed seeds.

What is measured (wall-clock time.perf_counter, best of N repeats: N = 3 below
level 8, N = 1 from level 8 on, unless a section says otherwise; nothing here
asserts a time). The kernels are the C library of planetbake/_native, built by
setup.py (``make .venv/.kernels``: the same flags, and here the same bytes, as
the wheel's); one small bake loads it and runs each kernel before anything is
timed (section 7 says what a fresh process pays for that).

1. Per LOD level (default 5, 6, 7, 8): the icosphere vertices and faces, and
   the seconds of each stage of a one-level bake of the default preset:
   subdivision  ``icosphere_levels([level])``
   noise        ``terrain.height.heights`` with the default ``Preset().terrain.params()``
   shading      ``pipeline.planet_mesh`` (displacement, palette, flat shading)
   writing      ``writers.write("glb", scene, "planet")`` on the scene that
                ``planetbake.bake`` makes for ``planet.lods = (level,)``
                (the default ocean sphere, level 5, is part of that scene).
2. Noise throughput, samples per second, on the same 1,000,000 random points
   (float64, ``numpy.random.default_rng(0)``, uniform in [-50, 50]^3), best of
   9, the candidates interleaved: ``planetbake.noise.perlin3`` on one thread
   (``planetbake._native.set_num_threads(1)``) and on all cores, pyfastnoiselite's Perlin
   (single-threaded C++; frequency 1, one octave, fed the points as a (3, n)
   float32 array, converted outside the timing) and the ``noise`` package's
   scalar ``pnoise3`` called in a Python loop over the first 100,000 points.
   Ratios are planetbake / peer (> 1 means planetbake is faster).
3. Fractal sums on the same points, one thread, 8 octaves: fbm, hetero and
   ridged as the cost of one octave in ``perlin3`` evaluations (interleaved
   with a ``perlin3`` run), and pyfastnoiselite's FBm and Ridged at 8 octaves.
4. Icosphere construction, ``icosphere_levels([n])`` beside
   ``trimesh.creation.icosphere(subdivisions=n)`` (default n = 6..9); the ratio
   is trimesh / planetbake (> 1 means planetbake is faster).
5. End to end at level 8: the default preset with ``--lod 8`` (four planet
   LODs, the ocean, the decorations; glb and usdc, the per-LOD glb files, the
   manifest) through ``planetbake.bake`` and ``planetbake.write_outputs`` into a
   temporary folder, beside ``benchmarks/naive_planet.py`` (trimesh icosphere,
   pyfastnoiselite ridged noise, vertex colours, trimesh's glb export; one
   mesh, one file), and the default preset cut down to that scope (one smooth
   LOD, no ocean or decorations, glb only), and beside writing the default
   bake's files alone (rendered beforehand, then ``output.commit_folder``:
   write, fsync, sha256), the floor under any bake of that output. In this
   process (best of 3, interleaved, with the default bake's stage seconds) and as fresh processes
   (``planetbake build`` and ``python benchmarks/naive_planet.py``: wall time
   and peak resident memory).
6. Memory per level (default 6, 7, 8, 9; ``--memory-levels 6 7 8 9 10`` adds
   level 10, about 12 GiB): ``planetbake build --lod N`` of the default preset
   in a fresh process, its peak resident set (``getrusage(RUSAGE_CHILDREN)``
   of a probe process whose only child it is) and wall time; the estimate of
   ``planetbake.resources`` beside it, the growth from level to level, and the
   (BASE_BYTES, BYTES_PER_FACE) that fit the measured peaks best.
7. Start-up: ``planetbake --help`` (best of 5), and what a fresh process pays
   before its first figure (median of 3): importing the core, loading the
   library (binding every wrapper's signatures), running the geometry, noise
   and fmath kernels once on a level-5 sphere, and a small bake (LODs 5 and 4)
   for the terrain, asset and hull kernels: every entry point at least once.
   Nothing is compiled at run time.

8. Bake targets (benchmarks/targets.py): bytes and encode seconds per target
   for the default preset at --lod 6 and 8, beside ``gltfpack -cc -vc 12`` on the
   generic bake's planet_LOD0.glb in the same run (also run alone:
   ``python benchmarks/targets.py``, into benchmarks/results/targets.json).
9. The portable build against the library it replaced (benchmarks/portable.py):
   Perlin and the 8-octave fbm per core over pyfastnoiselite, the level-9
   icosphere over trimesh, for this library and for 57ab19a's kernels.c
   compiled with its ``-march=native`` flags, in two fresh processes (AVX2, and
   ``PLANETBAKE_DISABLE_CPU_FEATURES=AVX2``); issue 21's target: each new ratio
   at least 0.9 of the old.
10. The wheel (benchmarks/install.py): built once (``pip wheel --no-deps``,
   auditwheel), installed into fresh venvs; the first ``planetbake build`` after
   ``pip install`` against the second (``--lod 8`` and the preset's own levels;
   target: at most 1.3x); site-packages of a fresh venv with the wheel, with its
   ``live`` extra, and with planetbake as it was at 57ab19a (numba, llvmlite).
11. Fresh processes (issue 13's targets): the naive script, like for like, the
   default bake, ``--help`` and ``presets``, the growth per level.
12. Maps and tiles (benchmarks/maps.py, issue 24): ``output.maps`` at 4096 x 2048,
   all kinds, per pixel against the terrain stage per LOD0 vertex; ``output.tiles``
   at level 7, thick: the tiles stage and writing beside the planet's stages.
13. Climate, erosion and water (benchmarks/water.py, issue 23): priority-flood
   and flow accumulation on the level-8 graph beside fastscapelib's on the same
   triangles and on a grid of the same cell count, and the three stages' seconds
   against the bake without them.
14. ``planetbake serve``'s viewer in headless Chromium (benchmarks/serve.py): page
   ready, seconds a frame on SwiftShader, the LOD drawn per camera distance (also
   run alone, into benchmarks/results/serve.json).

Results go to benchmarks/results/latest.json (keys sorted, with machine
information); a Markdown block for the README is printed last, under
'## README table'.

Usage: ``.venv/bin/python benchmarks/run.py [--quick] [--levels 5 6 7 8] [--ico-levels 6 7 8 9]
[--memory-levels 6 7 8 9] [--e2e-level 8]``; ``--quick`` skips the 57ab19a install.
"""

from __future__ import annotations

import argparse
import datetime
import functools
import gc
import hashlib
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from naive_planet import naive_planet
from noise import pnoise3
from pyfastnoiselite.pyfastnoiselite import FastNoiseLite, FractalType, NoiseType
from tables import markdown_table, text_table

import planetbake
import planetbake._native
from planetbake.bake_folder import render_files, write_outputs
from planetbake.geometry.icosphere import MAX_LEVEL, counts, icosphere_levels
from planetbake.noise import FRACTALS, perlin3
from planetbake.noise.fractal import FractalParams
from planetbake.output import commit_folder
from planetbake.pipeline import bake, planet_mesh
from planetbake.preset import Preset
from planetbake.preset.loader import with_overrides
from planetbake.resources import BASE_BYTES, BYTES_PER_FACE, estimate_peak_bytes
from planetbake.rng import permutation
from planetbake.terrain.height import altitudes, heights
from planetbake.writers import write

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "latest.json"

DEFAULT_LEVELS = (5, 6, 7, 8)
QUICK_LEVELS = (4, 5, 6)
DEFAULT_ICO_LEVELS = (6, 7, 8, 9)
DEFAULT_MEMORY_LEVELS = (6, 7, 8, 9)
MEMORY_REPEATS = 3  # bakes per level, the growth rows being their medians
E2E_LEVEL = 8
PORTABLE_ICO_LEVEL = 9  # issue 21's icosphere figure

NOISE_POINTS = 1_000_000
SCALAR_POINTS = 100_000  # pnoise3 is scalar: a Python loop over a subset
POINT_SPREAD = 50.0  # points uniform in [-POINT_SPREAD, POINT_SPREAD]^3
POINTS_SEED = 0  # numpy default_rng seed of the points
NOISE_SEED = 1  # planetbake permutation seed and FastNoiseLite seed
NOISE_REPEATS = 9
# The thread scaling again on a terrain-sized call: LOD 8's fractal sum is
# 655,362 vertices x 12 octaves, about 8 M evaluations per kernel call. At 1 M
# points a call takes about 12 ms, and waking the second thread on this shared
# VM costs anything from nothing to several ms. Measured into a reused output.
LARGE_NOISE_POINTS = 8_000_000
LARGE_NOISE_REPEATS = 3
FRACTAL_OCTAVES = 8
FRACTAL_REPEATS = 5
E2E_REPEATS = 3
HELP_REPEATS = 5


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


def interleaved_best(
    fns: dict[str, Callable[[], Any]], repeats: int
) -> tuple[dict[str, float], dict[str, Any]]:
    """Best wall time per candidate, the candidates taking turns (the machine's
    load drifts; turns spread it evenly), and each one's result of its best run."""
    best = {name: math.inf for name in fns}
    results: dict[str, Any] = {}
    for _ in range(repeats):
        for name, fn in fns.items():
            gc.collect()
            t0 = time.perf_counter()
            result = fn()
            seconds = time.perf_counter() - t0
            if seconds < best[name]:
                best[name], results[name] = seconds, result
    return best, results


def cpu_threads() -> int:
    """Threads the parallel kernels use by default: the CPUs this process may run on."""
    planetbake._native.set_num_threads(0)
    return planetbake._native.threads()


def on_threads(n: int, fn: Callable[[], Any]) -> Callable[[], Any]:
    """``fn`` run with the kernels limited to ``n`` threads."""

    def run() -> Any:
        planetbake._native.set_num_threads(n)
        return fn()

    return run


PROBE = (
    "import json, resource, subprocess, sys, time\n"
    "t0 = time.perf_counter()\n"
    "subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL)\n"
    "wall = time.perf_counter() - t0\n"
    "use = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
    "print(json.dumps({'wall_seconds': wall, 'peak_bytes': use.ru_maxrss * 1024,\n"
    "                  'cpu_seconds': use.ru_utime + use.ru_stime}))\n"
)


def probe(cmd: Sequence[str], env: dict[str, str] | None = None, cwd: Path | None = None) -> dict:
    """Wall time, CPU seconds (user + system) and peak resident bytes of ``cmd``, a fresh
    process (in the working folder ``cwd``, default this one's).

    A probe process runs ``cmd`` as its only child, so RUSAGE_CHILDREN's
    ru_maxrss (KiB on Linux) is that child's peak alone.
    """
    # As installed: Python writes and reuses the .pyc files (a shell with
    # PYTHONDONTWRITEBYTECODE set would compile every module again per process).
    env = {
        k: v
        for k, v in (os.environ if env is None else env).items()
        if k != "PYTHONDONTWRITEBYTECODE"
    }
    out = subprocess.run(
        [sys.executable, "-c", PROBE, *cmd],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
    )
    return json.loads(out.stdout)


def planetbake_command(*args: str) -> list[str]:
    """The ``planetbake`` console script of this interpreter's environment, with ``args``."""
    script = Path(sys.executable).with_name("planetbake")
    if script.exists():
        return [str(script), *args]
    return [sys.executable, "-m", "planetbake", *args]


# --------------------------------------------------------------------------- benchmarks


def lod_preset(level: int) -> Preset:
    """The default preset with a single planet LOD at ``level``."""
    return Preset.model_validate({"planet": {"lods": [level]}})


def warm_up() -> float:
    """Load the library and run the kernels once (a small bake and each fractal); its seconds.

    Nothing is compiled any more; what stays is the first touch of the library's
    pages and of numpy's, which would otherwise fall on the first figure."""
    t0 = time.perf_counter()
    bake(Preset.model_validate({"planet": {"lods": [3, 2]}}))
    pts = noise_points(1000)
    perm = permutation(NOISE_SEED, "bench")
    perlin3(pts, perm)
    for fn in FRACTALS.values():
        fn(pts, perm, FractalParams())
    return time.perf_counter() - t0


def bench_lod(level: int) -> dict:
    """Seconds per bake stage for a one-level planet at subdivision ``level``."""
    repeats = repeats_for(level)
    preset = lod_preset(level)
    terrain = Preset().terrain.params()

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


def fast_noise(fractal: FractalType | None = None, octaves: int = 1) -> FastNoiseLite:
    """pyfastnoiselite's Perlin at frequency 1, optionally as a fractal sum."""
    fnl = FastNoiseLite(seed=NOISE_SEED)
    fnl.noise_type = NoiseType.NoiseType_Perlin
    fnl.frequency = 1.0
    if fractal is not None:
        fnl.fractal_type = fractal
        fnl.fractal_octaves = octaves
    return fnl


def bench_noise(points: np.ndarray, scalar_points: int = SCALAR_POINTS) -> dict:
    """Single-octave 3D Perlin noise throughput of planetbake, on one and all cores, and peers."""
    n = points.shape[0]
    cores = cpu_threads()
    perm = permutation(NOISE_SEED, "bench")
    ours = functools.partial(perlin3, points, perm)
    coords = np.ascontiguousarray(points.T, dtype=np.float32)  # (3, n), its input type
    times, values = interleaved_best(
        {
            "one": on_threads(1, ours),
            "all": on_threads(cores, ours),
            "fast": functools.partial(fast_noise().gen_from_coords, coords),
        },
        NOISE_REPEATS,
    )
    planetbake._native.set_num_threads(0)
    assert values["one"].tobytes() == values["all"].tobytes(), "thread count changed the noise"

    subset = points[:scalar_points].tolist()

    def scalar_loop() -> list[float]:
        return [pnoise3(x, y, z) for x, y, z in subset]

    t_scalar, scalar_values = best_of(scalar_loop, 3)

    large = noise_points(LARGE_NOISE_POINTS)
    # Into one reused output: a fresh 64 MB array costs more in page faults
    # (serialised across threads on this VM) than the noise does.
    big = functools.partial(perlin3, large, perm, np.empty(LARGE_NOISE_POINTS))
    t_large, _ = interleaved_best(
        {"one": on_threads(1, big), "all": on_threads(cores, big)}, LARGE_NOISE_REPEATS
    )
    planetbake._native.set_num_threads(0)
    del large

    one = _throughput(n, times["one"], values["one"])
    one["threads"] = 1
    every = _throughput(n, times["all"], values["all"])
    every["threads"] = cores
    fast = _throughput(n, times["fast"], values["fast"])
    scalar = _throughput(len(subset), t_scalar, scalar_values)
    for peer in (fast, scalar):  # per core: both peers run on one thread
        peer["ratio_planetbake_over_peer"] = one["samples_per_second"] / peer["samples_per_second"]
    return {
        "load_average": load_average(),
        "planetbake_perlin3_one_thread": one,
        "planetbake_perlin3_all_threads": every,
        "pyfastnoiselite_perlin": fast,
        "noise_pnoise3_loop": scalar,
        "thread_scaling": times["one"] / times["all"],
        "thread_scaling_large": {
            "points": LARGE_NOISE_POINTS,
            "one_thread_seconds": t_large["one"],
            "all_threads_seconds": t_large["all"],
            "scaling": t_large["one"] / t_large["all"],
        },
        "all_cores_over_pyfastnoiselite": every["samples_per_second"] / fast["samples_per_second"],
    }


def bench_fractals(points: np.ndarray, octaves: int = FRACTAL_OCTAVES) -> dict:
    """Seconds of each fractal sum at ``octaves`` octaves, one thread, per octave in perlin3s."""
    perm = permutation(NOISE_SEED, "bench")
    params = FractalParams(octaves=octaves)
    coords = np.ascontiguousarray(points.T, dtype=np.float32)
    fns: dict[str, Callable[[], Any]] = {
        "perlin3": on_threads(1, functools.partial(perlin3, points, perm))
    }
    for kind, fn in FRACTALS.items():
        fns[kind] = on_threads(1, functools.partial(fn, points, perm, params))
    peers = {"FBm": FractalType.FractalType_FBm, "Ridged": FractalType.FractalType_Ridged}
    for name, kind in peers.items():
        fns[f"pyfastnoiselite {name}"] = functools.partial(
            fast_noise(kind, octaves).gen_from_coords, coords
        )
    times, _ = interleaved_best(fns, FRACTAL_REPEATS)
    planetbake._native.set_num_threads(0)
    one = times.pop("perlin3")
    return {
        "octaves": octaves,
        "points": int(points.shape[0]),
        "perlin3_seconds": one,
        # Seconds of a sum over octaves * one perlin3 call: 1 = an octave costs one evaluation.
        "sums": {
            name: {"seconds": t, "perlin3_per_octave": t / (octaves * one)}
            for name, t in times.items()
        },
        "ratio_pyfastnoiselite_over_planetbake": {
            "fbm": times["pyfastnoiselite FBm"] / times["fbm"],
            "ridged": times["pyfastnoiselite Ridged"] / times["ridged"],
        },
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


# The naive script's scope: one smooth indexed mesh with vertex colours, one glb.
LIKE_FOR_LIKE = {
    "planet": {"shading": "smooth"},
    "palette": {"per_face": False},
    "ocean": {"enabled": False},
    "vegetation": [],
    "rocks": {"enabled": False},
    "clouds": {"enabled": False},
    "ring": {"enabled": False},
    "output": {"formats": ["glb"], "lod_files": False, "colliders": False},
}


def like_for_like_preset(level: int) -> Preset:
    """The default preset cut down to what naive_planet.py makes, at subdivision ``level``."""
    data = Preset().canonical()
    for key, value in LIKE_FOR_LIKE.items():
        if key in Preset.model_fields:  # keys of features this version has
            data[key] = {**data[key], **value} if isinstance(value, dict) else value
    data["planet"]["lods"] = [level]
    return Preset.model_validate(data)


def bench_end_to_end(level: int = E2E_LEVEL) -> dict:
    """The default preset at --lod ``level``, baked and written, beside naive_planet.py."""
    preset = with_overrides(Preset(), lod=level)
    small = like_for_like_preset(level)
    with tempfile.TemporaryDirectory(prefix="planetbake-bench-") as tmp:
        root = Path(tmp)

        def run(p: Preset, name: str) -> Callable[[], dict]:
            def go() -> dict:
                stages: dict[str, float] = {}
                t0 = time.perf_counter()
                scene = bake(p, stages.__setitem__)
                t1 = time.perf_counter()
                result = write_outputs(scene, p, root / name)
                t2 = time.perf_counter()
                sizes = [(result.folder / f).stat().st_size for f in result.files]
                stages["write_outputs"] = t2 - t1
                return {"bake": t1 - t0, "stages": stages, "files": len(sizes), "bytes": sum(sizes)}

            return go

        def naive() -> dict:
            data = naive_planet(level)
            (root / "naive.glb").write_bytes(data)
            return {"files": 1, "bytes": len(data)}

        # The floor under any bake of this output: its files, already in
        # memory, written, synced and hashed (commit_folder), nothing made.
        files = render_files(bake(preset), preset)

        def listing(records: dict) -> dict[str, bytes]:
            # A manifest, as a bake's, so the next run may replace this folder.
            doc = {"generator": "planetbake bench", "files": [{"path": n} for n in sorted(records)]}
            return {"manifest.json": json.dumps(doc).encode()}

        def write_only() -> dict:
            commit_folder(files, root / "write-only" / preset.name, listing)
            return {"files": len(files), "bytes": sum(len(d) for d in files.values())}

        times, parts = interleaved_best(
            {
                "planetbake": run(preset, "default"),
                "like_for_like": run(small, "like-for-like"),
                "naive": naive,
                "write_only": write_only,
            },
            E2E_REPEATS,
        )
        files.clear()  # the bytes are no longer needed
        fresh = {
            "planetbake": probe(
                planetbake_command("build", "--lod", str(level), "-o", str(root / "cli"), "-q")
            ),
            "naive": probe(
                [
                    sys.executable,
                    str(HERE / "naive_planet.py"),
                    "--level",
                    str(level),
                    "--out",
                    str(root / "cli-naive.glb"),
                ]
            ),
        }
    return {
        "level": level,
        "lods": list(preset.planet.lods),
        "formats": list(preset.target.formats),
        "repeats": E2E_REPEATS,
        "in_process": {
            **{name: {"seconds": t, **parts[name]} for name, t in times.items()},
            "ratio_naive_over_planetbake": times["naive"] / times["planetbake"],
            "ratio_naive_over_like_for_like": times["naive"] / times["like_for_like"],
            "ratio_naive_over_write_only": times["naive"] / times["write_only"],
        },
        "fresh_process": {
            **fresh,
            "ratio_naive_over_planetbake": fresh["naive"]["wall_seconds"]
            / fresh["planetbake"]["wall_seconds"],
            "memory_ratio_planetbake_over_naive": fresh["planetbake"]["peak_bytes"]
            / fresh["naive"]["peak_bytes"],
        },
    }


def bench_decorations(level: int = 7, repeats: int = 3) -> dict:
    """Asset generation per kind (3 variants with their LODs) and placement of every
    layer of the default preset on a LOD-``level`` planet, with instance counts."""
    from planetbake.assets import ASSET_KINDS, asset_lods
    from planetbake.decorations import decorate

    kinds = {}
    for kind in ASSET_KINDS:
        seconds, chains = best_of(lambda k=kind: [asset_lods(k, 1, v) for v in range(3)], repeats)
        kinds[kind] = {"seconds": seconds, "faces_lod0": int(sum(c[0].face_count for c in chains))}
    preset = lod_preset(level)
    scene = bake(preset)
    surface = scene.node("planet").mesh.triangles().astype(np.float64)
    top = float(np.sqrt((surface**2).sum(-1)).max())
    seconds, instancers = best_of(lambda: decorate(preset, surface, top, level), repeats)
    return {
        "level": level,
        "faces": int(surface.shape[0]),
        "kinds": kinds,
        "decorate_seconds": seconds,
        "instances": {i.name: i.count for i in instancers},
    }


def decoration_rows(dec: dict) -> tuple[list[str], list[list[str]]]:
    headers = ["asset / layer", "count", "faces (LOD0)", "seconds"]
    rows = [
        [f"{k} x3 with LODs", "3", f"{v['faces_lod0']:,}", f"{v['seconds']:.4f}"]
        for k, v in dec["kinds"].items()
    ]
    total = sum(dec["instances"].values())
    rows.append(
        [
            f"decorate (assets + placement), LOD {dec['level']}",
            f"{total:,}",
            "-",
            f"{dec['decorate_seconds']:.4f}",
        ]
    )
    rows += [[f"  {name}", f"{n:,}", "-", "-"] for name, n in dec["instances"].items()]
    return headers, rows


def fit_estimate(rows: Sequence[dict]) -> dict:
    """(BASE_BYTES, BYTES_PER_FACE) minimising the squared relative error over ``rows``."""
    faces = np.array([r["faces"] for r in rows], dtype=np.float64)
    peak = np.array([r["peak_bytes"] for r in rows], dtype=np.float64)
    design = np.stack([1.0 / peak, faces / peak], axis=1)
    if len(rows) < 2:
        return {}
    (base, per_face), *_ = np.linalg.lstsq(design, np.ones_like(peak), rcond=None)
    fitted = (base + per_face * faces) / peak - 1.0
    return {
        "base_bytes": float(base),
        "bytes_per_face": float(per_face),
        "max_abs_error": float(np.abs(fitted).max()),
    }


def bench_memory(levels: Sequence[int], repeats: int = MEMORY_REPEATS) -> dict:
    """Peak memory and wall time of ``planetbake build --lod N`` per level, beside the estimate.

    Each level ``repeats`` times, the levels taking turns, each run into a new
    folder (no earlier bake to replace); the row is the median wall time and the
    median peak. One run per level made the 8 -> 9 growth swing between 3.8x and
    4.8x on the same code: level 9 touches about 3 GB, and how fast the kernel
    hands out fresh pages varies from run to run on a shared machine.
    """
    runs: dict[int, list[dict]] = {level: [] for level in levels}
    for _ in range(repeats):
        for level in levels:
            with tempfile.TemporaryDirectory(prefix="planetbake-bench-") as tmp:
                runs[level].append(
                    probe(planetbake_command("build", "--lod", str(level), "-o", tmp, "-q"))
                )
    rows = []
    for level in levels:
        walls = sorted(r["wall_seconds"] for r in runs[level])
        peaks = sorted(r["peak_bytes"] for r in runs[level])
        cpus = sorted(r["cpu_seconds"] for r in runs[level])
        measured = {
            "wall_seconds": walls[len(walls) // 2],
            "peak_bytes": peaks[len(peaks) // 2],
            "cpu_seconds": cpus[len(cpus) // 2],
            "all_wall_seconds": [r["wall_seconds"] for r in runs[level]],
        }
        estimate = estimate_peak_bytes(with_overrides(Preset(), lod=level))
        rows.append(
            {
                "level": level,
                "faces": counts(level)[1],
                **measured,
                "estimate_bytes": estimate,
                "estimate_error": estimate / measured["peak_bytes"] - 1.0,
            }
        )
        print(
            f"  level {level}: {measured['peak_bytes'] / 2**20:,.0f} MiB peak, "
            f"{measured['wall_seconds']:.2f} s (median of {repeats})",
            flush=True,
        )
    growth = [
        {
            "from": a["level"],
            "to": b["level"],
            "time": b["wall_seconds"] / a["wall_seconds"],
            "memory": b["peak_bytes"] / a["peak_bytes"],
        }
        for a, b in zip(rows, rows[1:], strict=False)
        if b["level"] == a["level"] + 1
    ]
    return {
        "levels": rows,
        "growth": growth,
        "estimate": {"base_bytes": BASE_BYTES, "bytes_per_face": BYTES_PER_FACE},
        "best_fit": fit_estimate(rows),
    }


FIRST_USE = (
    "import time\n"
    "t0 = time.perf_counter()\n"
    "import numpy as np\n"
    "from planetbake import fmath\n"
    "from planetbake.geometry import mesh\n"
    "from planetbake.geometry.icosphere import icosphere_levels\n"
    "from planetbake.noise import FRACTALS, perlin3\n"
    "from planetbake.noise.fractal import FractalParams\n"
    "from planetbake.pipeline import bake\n"
    "from planetbake.preset import Preset\n"
    "t1 = time.perf_counter()\n"
    "import planetbake._native as native\n"
    "from planetbake._native import assets, geometry, hull, noise, terrain\n"
    "from planetbake._native import fmath as _fmath\n"
    "native.library()\n"
    "t2 = time.perf_counter()\n"
    "spheres = icosphere_levels([4, 5])\n"
    "v, f = spheres[5].vertices, spheres[5].faces\n"
    "mesh.normalize(v)\n"
    "mesh.face_normals(v, f)\n"
    "mesh.vertex_normals(v, f)\n"
    "mesh.vertex_normals(spheres[4].vertices, spheres[4].faces)\n"
    "positions, normals, _ = mesh.flat_shade(v, f, v)\n"
    "mesh.face_rows(normals)\n"
    "perm = np.arange(256)\n"
    "perlin3(v, perm)\n"
    "for fn in FRACTALS.values():\n"
    "    fn(v, perm, FractalParams())\n"
    "x = v[:, 0].copy()\n"
    "for fn in (fmath.sin, fmath.cos, fmath.sincos, fmath.arcsin, fmath.arccos, fmath.exp):\n"
    "    fn(x)\n"
    "fmath.log(x + 2.0)\n"
    "fmath.arctan2(x, v[:, 1])\n"
    "fmath.power(x + 2.0, 0.5)\n"
    "t3 = time.perf_counter()\n"
    "bake(Preset.model_validate({'planet': {'lods': [5, 4]}}))\n"
    "t4 = time.perf_counter()\n"
    "print(t1 - t0, t2 - t1, t3 - t2, t4 - t3)\n"
)


def first_use(env: dict[str, str] | None = None) -> dict:
    """A fresh process: seconds to import the core, to load the library (and bind every
    wrapper's signatures), to run the geometry, noise and fmath kernels once on a
    level-5 sphere, and to bake a small planet (LODs 5 and 4: the terrain, asset and
    hull kernels). Together they call each of the library's entry points at least once."""
    out = subprocess.run(
        [sys.executable, "-c", FIRST_USE], check=True, capture_output=True, text=True, env=env
    )
    t_import, t_load, t_kernels, t_bake = (float(x) for x in out.stdout.split())
    return {
        "import_seconds": t_import,
        "load_seconds": t_load,
        "kernels_seconds": t_kernels,
        "small_bake_seconds": t_bake,
    }


def bench_startup(repeats: int = 3) -> dict:
    """planetbake --help, and what a fresh process pays before its first figure (median of
    ``repeats`` processes, by their total)."""
    help_cmd = planetbake_command("--help")

    def run_help() -> None:
        subprocess.run(help_cmd, check=True, stdout=subprocess.DEVNULL)

    t_help, _ = best_of(run_help, HELP_REPEATS)
    runs = sorted((first_use() for _ in range(repeats)), key=lambda r: sum(r.values()))
    return {"help_seconds": t_help, "first_use": runs[len(runs) // 2], "repeats": repeats}


# median of 5 fresh processes per row, the rows taking turns (of 3, a row wandered by 0.1 s)
FRESH_REPEATS = 5
STARTUP_REPEATS = 5


def write_preset_file(preset: Preset, path: Path) -> Path:
    """``preset`` as a YAML file that ``planetbake build`` reads back to the same Preset."""
    import yaml

    path.write_text(yaml.safe_dump(preset.canonical(), sort_keys=False), encoding="utf-8")
    return path


def median_probes(commands: dict[str, list[str]], repeats: int, env: dict | None = None) -> dict:
    """Each command ``repeats`` times as a fresh process, taking turns; per name, the run
    of median wall time, with every wall time listed."""
    runs: dict[str, list[dict]] = {name: [] for name in commands}
    for _ in range(repeats):
        for name, cmd in commands.items():
            runs[name].append(probe(cmd, env))
    out = {}
    for name, rs in runs.items():
        rs = sorted(rs, key=lambda r: r["wall_seconds"])
        out[name] = {**rs[len(rs) // 2], "all_wall_seconds": [r["wall_seconds"] for r in rs]}
    return out


def bench_fresh(level: int = E2E_LEVEL, repeats: int = FRESH_REPEATS) -> dict:
    """Fresh processes side by side: the naive script, planetbake like for like, the default bake."""
    with tempfile.TemporaryDirectory(prefix="planetbake-fresh-") as tmp:
        root = Path(tmp)
        small = write_preset_file(like_for_like_preset(level), root / "like-for-like.yaml")
        # The default bake without its per-LOD glb files (a copy of planet.glb's levels):
        # how much of the default row is bytes on disk.
        lean = Preset().canonical()
        lean["output"] = {**lean["output"], "lod_files": False}
        lean_file = write_preset_file(
            with_overrides(Preset.model_validate(lean), lod=level), root / "no-lod-files.yaml"
        )
        naive = [
            sys.executable,
            str(HERE / "naive_planet.py"),
            "--level",
            str(level),
            "--out",
            str(root / "naive.glb"),
        ]
        rows = median_probes(
            {
                "naive": naive,
                # Each into its own folder, as the naive script overwrites its own file:
                # in one folder (both presets are named "default") every run would
                # first delete the other's bake (427 MiB for the default one).
                "like_for_like": planetbake_command(
                    "build", str(small), "-o", str(root / "like-for-like"), "-q"
                ),
                "default": planetbake_command(
                    "build", "--lod", str(level), "-o", str(root / "default"), "-q"
                ),
                "default_no_lod_files": planetbake_command(
                    "build", str(lean_file), "-o", str(root / "no-lod-files"), "-q"
                ),
                # What any Python program that uses numpy pays before its first line.
                "numpy_floor": [sys.executable, "-c", "import numpy"],
            },
            repeats,
        )
    naive_s = rows["naive"]["wall_seconds"]
    return {
        "level": level,
        "repeats": repeats,
        "load_average": load_average(),
        **rows,
        "like_for_like_over_naive": rows["like_for_like"]["wall_seconds"] / naive_s,
        "default_over_naive": rows["default"]["wall_seconds"] / naive_s,
        "default_no_lod_files_over_naive": rows["default_no_lod_files"]["wall_seconds"] / naive_s,
        "numpy_floor_over_naive": rows["numpy_floor"]["wall_seconds"] / naive_s,
        "cpu_like_for_like_over_naive": rows["like_for_like"]["cpu_seconds"]
        / rows["naive"]["cpu_seconds"],
        "cpu_default_over_naive": rows["default"]["cpu_seconds"] / rows["naive"]["cpu_seconds"],
    }


def bench_commands(repeats: int = STARTUP_REPEATS) -> dict:
    """``planetbake --help`` and ``planetbake presets`` as fresh processes, best of ``repeats``."""
    rows = {}
    for name, args in {"help": ("--help",), "presets": ("presets",)}.items():
        runs = [probe(planetbake_command(*args)) for _ in range(repeats)]
        best = min(runs, key=lambda r: r["wall_seconds"])
        rows[name] = {**best, "all_wall_seconds": sorted(r["wall_seconds"] for r in runs)}
    return rows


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


def load_average() -> list[float]:
    """The 1, 5 and 15 minute load averages: other work on the machine skews the figures."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def machine_info() -> dict:
    """Where the figures were measured."""
    return {
        "load_average_at_start": load_average(),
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
        "kernels_sha256": hashlib.sha256(planetbake._native.LIBRARY.read_bytes()).hexdigest(),
        "cpu_features": planetbake._native.cpu_features(),
        "trimesh": trimesh.__version__,
        "pyfastnoiselite": metadata.version("pyfastnoiselite"),
        "noise": metadata.version("noise"),
    }


def _si(x: float) -> str:
    """Samples per second, as 12.3 M/s."""
    return f"{x / 1e6:.2f} M/s"


def _mib(n: float) -> str:
    return f"{n / 2**20:,.0f}"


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
    "planetbake_perlin3_one_thread": "planetbake perlin3 (compiled, float64), 1 thread",
    "planetbake_perlin3_all_threads": "planetbake perlin3 (compiled, float64), all cores",
    "pyfastnoiselite_perlin": "pyfastnoiselite Perlin (C++, float32), 1 thread",
    "noise_pnoise3_loop": "noise pnoise3 (C, Python loop)",
}


def noise_rows(noise: dict) -> tuple[list[str], list[list[str]]]:
    headers = ["noise, 1 octave", "points", "samples/s", "planetbake 1 thread / peer"]
    rows = []
    for key, label in NOISE_LABELS.items():
        r = noise[key]
        ratio = r.get("ratio_planetbake_over_peer")
        if key == "planetbake_perlin3_all_threads":
            label = f"{label} ({r['threads']})"
        rows.append(
            [
                label,
                f"{r['samples']:,}",
                _si(r["samples_per_second"]),
                "-" if ratio is None else f"{ratio:.2f}",
            ]
        )
    return headers, rows


def noise_line(noise: dict) -> str:
    return (
        f"All cores / one thread: x{noise['thread_scaling']:.2f} on 1 M points, "
        f"x{noise['thread_scaling_large']['scaling']:.2f} on "
        f"{noise['thread_scaling_large']['points'] / 1e6:.0f} M; all cores / pyfastnoiselite: "
        f"{noise['all_cores_over_pyfastnoiselite']:.2f} (load average {noise['load_average']})."
    )


def fractal_rows(fractals: dict) -> tuple[list[str], list[list[str]]]:
    headers = [
        f"fractal sum, {fractals['octaves']} octaves, 1 thread",
        "seconds",
        "octave / planetbake perlin3",
        "peer / planetbake",
    ]
    speedup = fractals["ratio_pyfastnoiselite_over_planetbake"]
    rows = [
        [
            f"planetbake {name}" if name in speedup or name == "hetero" else name,
            f"{r['seconds']:.4f}",
            f"{r['perlin3_per_octave']:.2f}",
            f"{speedup[name]:.2f}" if name in speedup else "-",
        ]
        for name, r in fractals["sums"].items()
    ]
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


def e2e_rows(e2e: dict) -> tuple[list[str], list[list[str]]]:
    headers = [
        f"end to end, level {e2e['level']}",
        "files",
        "MiB written",
        "in process s",
        "naive / this",
        "fresh process s",
        "peak MiB",
    ]
    labels = {
        "planetbake": f"planetbake, default preset --lod {e2e['level']} "
        f"(LODs {', '.join(map(str, e2e['lods']))}; " + " + ".join(e2e["formats"]) + ")",
        "like_for_like": "planetbake, like for like (one smooth LOD, glb only)",
        "naive": "naive_planet.py (trimesh + pyfastnoiselite, one glb)",
        "write_only": "writing the default bake's files only (already in memory)",
    }
    inside, fresh = e2e["in_process"], e2e["fresh_process"]
    rows = []
    for key, label in labels.items():
        r = inside[key]
        rows.append(
            [
                label,
                str(r["files"]),
                _mib(r["bytes"]),
                f"{r['seconds']:.2f}",
                f"{inside['naive']['seconds'] / r['seconds']:.2f}",
                f"{fresh[key]['wall_seconds']:.2f}" if key in fresh else "-",
                _mib(fresh[key]["peak_bytes"]) if key in fresh else "-",
            ]
        )
    return headers, rows


def stage_line(e2e: dict) -> str:
    stages = e2e["in_process"]["planetbake"]["stages"]
    return "stages of the default bake: " + ", ".join(
        f"{name} {seconds:.2f} s" for name, seconds in stages.items()
    )


def memory_rows(memory: dict) -> tuple[list[str], list[list[str]]]:
    headers = [
        "planetbake build --lod",
        "faces",
        "wall s",
        "peak MiB",
        "estimate MiB",
        "estimate error",
        "time growth",
        "memory growth",
    ]
    growth = {g["to"]: g for g in memory["growth"]}
    rows = []
    for r in memory["levels"]:
        g = growth.get(r["level"])
        rows.append(
            [
                str(r["level"]),
                f"{r['faces']:,}",
                f"{r['wall_seconds']:.2f}",
                _mib(r["peak_bytes"]),
                _mib(r["estimate_bytes"]),
                f"{100 * r['estimate_error']:+.0f} %",
                "-" if g is None else f"{g['time']:.2f}",
                "-" if g is None else f"{g['memory']:.2f}",
            ]
        )
    return headers, rows


def startup_line(startup: dict) -> str:
    r = startup["first_use"]
    return (
        f"Start-up: `planetbake --help` {startup['help_seconds']:.3f} s. A fresh process "
        f"(median of {startup['repeats']}) imports the core (numpy, the kernels' modules, the "
        f"pipeline and the preset model) in {r['import_seconds']:.2f} s, loads the library and "
        f"binds every wrapper's signatures in {r['load_seconds']:.3f} s, runs the geometry, "
        f"noise and fmath kernels once on a level-5 sphere in {r['kernels_seconds']:.3f} s and "
        f"bakes a small planet (LODs 5 and 4: the terrain, asset and hull kernels) in "
        f"{r['small_bake_seconds']:.2f} s; nothing is compiled."
    )


def fresh_rows(results: dict) -> tuple[list[str], list[list[str]]]:
    """The fresh-process targets of issue 13: each figure beside its target."""
    headers = ["fresh processes", "wall s", "CPU s", "peak MiB", "ratio", "target"]
    rows = []
    fresh = results.get("fresh")
    if fresh:
        level = fresh["level"]
        naive = fresh["naive"]
        for key, label, ratio, target in (
            ("naive", f"naive_planet.py --level {level}", None, ""),
            (
                "like_for_like",
                f"planetbake, like for like at level {level} (one smooth LOD, glb)",
                "like_for_like_over_naive",
                "<= 0.5 x naive",
            ),
            (
                "default",
                f"planetbake build --lod {level} (glb + usdc, every asset)",
                "default_over_naive",
                "<= 1.5 x naive",
            ),
            (
                "default_no_lod_files",
                "the same without the per-LOD glb files (output.lod_files: false)",
                "default_no_lod_files_over_naive",
                "",
            ),
            (
                "numpy_floor",
                "python -c 'import numpy' (what any numpy script pays first)",
                "numpy_floor_over_naive",
                "",
            ),
        ):
            if key not in fresh:  # results of an earlier version
                continue
            r = fresh[key]
            rows.append(
                [
                    label,
                    f"{r['wall_seconds']:.2f}",
                    f"{r['cpu_seconds']:.2f}",
                    _mib(r["peak_bytes"]),
                    "1" if ratio is None else f"{fresh[ratio]:.2f} x naive",
                    target,
                ]
            )
        del naive
    commands = results.get("commands")
    if commands:
        for key, label in (("help", "planetbake --help"), ("presets", "planetbake presets")):
            r = commands[key]
            rows.append(
                [
                    label,
                    f"{r['wall_seconds']:.3f}",
                    f"{r['cpu_seconds']:.3f}",
                    _mib(r["peak_bytes"]),
                    "",
                    "< 0.3 s",
                ]
            )
    memory = results.get("memory")
    if memory:
        for g in memory["growth"]:
            if g["to"] >= 8:
                rows.append(
                    [
                        f"growth, level {g['from']} -> {g['to']}",
                        f"{g['time']:.2f} x",
                        "",
                        f"{g['memory']:.2f} x",
                        "",
                        "<= 4.4 x each",
                    ]
                )
    return headers, rows


def load_line(results: dict) -> str:
    """How busy the machine was: the load averages at the start and at the fresh rows."""
    parts = [f"at the start {results['machine']['load_average_at_start']}"]
    for key, what in (
        ("fresh", "the fresh rows"),
        ("install", "the wheel's rows"),
        ("portable", "the portable build's rows"),
    ):
        if key in results:
            load = results[key].get("load_average") or results[key]["avx2"]["load_average"]
            parts.append(f"at {what} {load}")
    return (
        "Load average (1, 5, 15 min) "
        + ", ".join(parts)
        + f" on {results['machine']['cpu_count']} CPUs."
    )


def cpu_line(features: dict[str, bool]) -> str:
    """Which instruction sets the kernels ran: the baseline, and what the CPU added."""
    used = [name for name, on in features.items() if on]
    return "baseline + " + " + ".join(used) if used else "baseline only"


def readme_block(results: dict) -> str:
    m = results["machine"]
    cpu = m["cpu_model"] or m["processor"] or m["machine"]
    note = (
        f"Measured {m['date']} on {cpu} ({m['cpu_count']} CPUs), Python {m['python']}, "
        f"numpy {m['numpy']}, kernels {cpu_line(results['versions']['cpu_features'])}; best of 3 "
        f"(1 from level 8), `make bench`."
    )
    tables = [
        markdown_table(*lod_rows(results["lod"])),
        markdown_table(*noise_rows(results["noise"])),
        noise_line(results["noise"]),
        markdown_table(*fractal_rows(results["fractals"])),
        markdown_table(*ico_rows(results["icosphere"])),
    ]
    if "end_to_end" in results:
        tables.append(markdown_table(*e2e_rows(results["end_to_end"])))
        tables.append(stage_line(results["end_to_end"]) + ".")
    if "memory" in results:
        tables.append(markdown_table(*memory_rows(results["memory"])))
    if "decorations" in results:  # README shows it as plain text
        tables.append("```\n" + text_table(*decoration_rows(results["decorations"])) + "\n```")
    if "startup" in results:
        tables.append(startup_line(results["startup"]))
    if "targets" in results:
        tables.append(__import__("targets").markdown(results["targets"]))
    if "portable" in results:
        tables.append(__import__("portable").markdown(results["portable"]))
    if "install" in results:
        tables.append(__import__("install").markdown(results["install"]))
    if any(k in results for k in ("fresh", "commands")):
        tables.append(markdown_table(*fresh_rows(results)))
        tables.append(load_line(results))
    return "\n\n".join([note, *tables])


def save(results: dict, path: Path) -> None:
    """Write ``results`` as sorted JSON, through a temporary file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, path)


# --------------------------------------------------------------------------- main


def _levels(
    values: Sequence[int], flag: str, parser: argparse.ArgumentParser, allow_empty: bool = False
) -> list[int]:
    out = sorted(set(values))
    if (not out and not allow_empty) or (out and (out[0] < 0 or out[-1] > MAX_LEVEL)):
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
        "--memory-levels",
        type=int,
        nargs="*",
        help="levels of the memory table, each a fresh `planetbake build` "
        "(default 6 7 8 9; 10 needs about 12 GiB; none to skip)",
    )
    parser.add_argument(
        "--e2e-level",
        type=int,
        default=E2E_LEVEL,
        help=f"--lod of the end-to-end comparison (default {E2E_LEVEL})",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="levels 4 5 6 everywhere, no install of 57ab19a (a smoke run)",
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
    if args.memory_levels is None:
        args.memory_levels = args.levels if args.quick else list(DEFAULT_MEMORY_LEVELS)
    args.memory_levels = _levels(args.memory_levels, "--memory-levels", parser, allow_empty=True)
    if args.quick and args.e2e_level == E2E_LEVEL:
        args.e2e_level = QUICK_LEVELS[-1]
    args.e2e_level = _levels([args.e2e_level], "--e2e-level", parser)[0]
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
            "memory_levels": args.memory_levels,
            "e2e_level": args.e2e_level,
            "noise_points": NOISE_POINTS,
            "scalar_points": SCALAR_POINTS,
            "point_spread": POINT_SPREAD,
            "points_seed": POINTS_SEED,
            "noise_seed": NOISE_SEED,
            "preset_seed": Preset().seed,
            "threads": cpu_threads(),
            "timer": "time.perf_counter, best of 3 (1 from level 8); noise best of 9",
        },
    }

    print("== warm-up: load the library, run the kernels once ==", flush=True)
    results["warm_up_seconds"] = warm_up()
    print(f"{results['warm_up_seconds']:.2f} s\n", flush=True)

    print("== bake stages per LOD level (default preset, one LOD, glb) ==", flush=True)
    results["lod"] = [bench_lod(level) for level in args.levels]
    print(text_table(*lod_rows(results["lod"])), end="\n\n", flush=True)

    points = noise_points()
    print(f"== noise throughput ({NOISE_POINTS:,} points in [-50, 50]^3) ==", flush=True)
    results["noise"] = bench_noise(points)
    noise = results["noise"]
    print(text_table(*noise_rows(noise)), flush=True)
    print(noise_line(noise), end="\n\n", flush=True)

    print(f"== fractal sums ({FRACTAL_OCTAVES} octaves, 1 thread) ==", flush=True)
    results["fractals"] = bench_fractals(points)
    print(text_table(*fractal_rows(results["fractals"])), end="\n\n", flush=True)
    del points

    print("== icosphere construction beside trimesh ==", flush=True)
    results["icosphere"] = [bench_icosphere(level) for level in args.ico_levels]
    print(text_table(*ico_rows(results["icosphere"])), end="\n\n", flush=True)

    print("== decorations: asset generation and placement ==", flush=True)
    results["decorations"] = bench_decorations(7 if not args.quick else 5)
    print(text_table(*decoration_rows(results["decorations"])), end="\n\n", flush=True)

    print(f"== end to end, --lod {args.e2e_level}, beside naive_planet.py ==", flush=True)
    results["end_to_end"] = bench_end_to_end(args.e2e_level)
    print(text_table(*e2e_rows(results["end_to_end"])), flush=True)
    print(stage_line(results["end_to_end"]), end="\n\n", flush=True)

    if args.memory_levels:
        print("== peak memory of `planetbake build --lod N`, fresh processes ==", flush=True)
        results["memory"] = bench_memory(args.memory_levels, 1 if args.quick else MEMORY_REPEATS)
        memory = results["memory"]
        print(text_table(*memory_rows(memory)), flush=True)
        fit = memory["best_fit"]
        if fit:
            print(
                f"best fit: BASE_BYTES = {fit['base_bytes'] / 2**20:.0f} MiB, "
                f"BYTES_PER_FACE = {fit['bytes_per_face']:.0f} "
                f"(largest error {100 * fit['max_abs_error']:.0f} %)",
                flush=True,
            )
        print(flush=True)

    results["catalogue"] = __import__("catalogue").section()  # benchmarks/catalogue.py
    results["targets"] = __import__("targets").section()  # benchmarks/targets.py

    print("== start-up ==", flush=True)
    results["startup"] = bench_startup()
    print(startup_line(results["startup"]), end="\n\n", flush=True)

    # benchmarks/portable.py: issue 21's per-core and icosphere ratios against 57ab19a's library
    results["portable"] = __import__("portable").section(
        max(args.ico_levels) if args.quick else PORTABLE_ICO_LEVEL
    )
    # benchmarks/install.py: the wheel's first and second bakes, site-packages before and after
    results["install"] = __import__("install").section(probe, args.e2e_level, before=not args.quick)

    print(
        f"== fresh processes: --lod {args.e2e_level} beside naive_planet.py, commands ==",
        flush=True,
    )
    results["fresh"] = bench_fresh(args.e2e_level)
    results["commands"] = bench_commands()
    print(text_table(*fresh_rows(results)), flush=True)
    print(load_line(results), end="\n\n", flush=True)

    results["maps"] = __import__("maps").section(  # benchmarks/maps.py
        1024 if args.quick else 4096, tiles=5 if args.quick else 7
    )
    results["water"] = __import__("water").section(6 if args.quick else 8)  # benchmarks/water.py
    results["live"] = __import__("live").bench_live(args.quick)  # benchmarks/live.py
    results["serve"] = __import__("serve").bench_serve(args.quick)  # benchmarks/serve.py
    results["total_seconds"] = time.perf_counter() - t_start
    save(results, args.output)
    print(f"results: {args.output} ({results['total_seconds']:.1f} s in all)\n")
    print("## README table\n")
    print(readme_block(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
