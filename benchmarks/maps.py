"""Maps (output.maps) and hex tiles (output.tiles) beside the planet's own stages.

For the default preset with ``output.maps: {size: N}`` (all kinds: height,
normal, color; equirect, N x N/2) at ``--lod L``:

- maps: ``writers.maps.write_maps`` of the bake's ``SurfaceMaps`` (the height
  function at every pixel, normals, colours, the streamed PNGs; in memory, no
  disk), best of ``--repeats``;
- the planet: the stages of the same ``planetbake.bake`` (terrain: the height
  function at the level's vertices, and shade);
- per sample: seconds per pixel against seconds per LOD0 vertex of the terrain
  stage (the goal of issue 24: a pixel no dearer than a vertex), the bytes of
  each file, and the peak resident memory of the process after the maps
  (getrusage; the guard's estimate beside it, ``resources.maps_memory``).

And for the default preset with ``output.tiles: {level: T, style: thick}`` (default
T = 7: 163,842 tiles) at ``--lod T`` (a planet of the tiles' own level, glb): the
``tiles`` stage (the Goldberg dual, the altitudes at every centre and corner, the
prism mesh) and writing the tiles' files in memory (tiles.json, tiles.glb), beside
the same bake's terrain and shade stages, and the files' bytes.

Wall-clock time.perf_counter; nothing here asserts a time.

    python benchmarks/maps.py [--size 4096] [--lod 6] [--tiles 7] [--repeats 1]
        # prints the tables, writes results/maps.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import resource
import time
from pathlib import Path

from tables import text_table

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "maps.json"


def bench(size: int, lod: int, repeats: int) -> dict:
    """The figures of one run (see the module's docstring)."""
    from planetbake.parts import Parts
    from planetbake.pipeline import bake
    from planetbake.preset.loader import load_preset_text
    from planetbake.resources import MiB, maps_memory
    from planetbake.writers.maps import write_maps

    text = f"planet: {{lods: [{lod}]}}\noutput: {{formats: [glb], maps: {{size: {size}}}}}\n"
    preset = load_preset_text(text, "bench.yaml")
    assert preset.output.maps is not None
    stages: dict[str, float] = {}
    scene = bake(preset, lambda name, seconds: stages.__setitem__(name, seconds))
    assert scene.maps is not None
    best, files = float("inf"), dict[str, Parts]()
    for _ in range(repeats):
        t0 = time.perf_counter()
        files = write_maps(scene.maps)
        best = min(best, time.perf_counter() - t0)
    pixels = size * (size // 2)
    vertices = 10 * 4**lod + 2
    return {
        "size": [size, size // 2],
        "lod": lod,
        "kinds": list(scene.maps.kinds),
        "maps_seconds": best,
        "terrain_seconds": stages["terrain"],
        "shade_seconds": stages["shade"],
        "ns_per_pixel": best / pixels * 1e9,
        "ns_per_vertex": stages["terrain"] / vertices * 1e9,
        "bytes": {name: len(data) for name, data in files.items()},
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "estimate_mib": maps_memory(scene.maps.kinds, "equirect", size) / MiB,
        "load_average": list(os.getloadavg()),
        "date": datetime.date.today().isoformat(),
    }


def bench_tiles(level: int, repeats: int) -> dict:
    """The tiles' figures (see the module's docstring)."""
    from planetbake.pipeline import bake
    from planetbake.preset.loader import load_preset_text
    from planetbake.writers.tiles import _parts

    text = (
        f"planet: {{lods: [{level}]}}\n"
        f"output: {{formats: [glb], tiles: {{level: {level}, style: thick}}}}\n"
    )
    preset = load_preset_text(text, "bench.yaml")
    best: dict[str, float] = {}
    scene = None
    for _ in range(repeats):
        stages: dict[str, float] = {}
        scene = bake(preset, lambda name, seconds, st=stages: st.__setitem__(name, seconds))
        best = stages if not best or stages["tiles"] < best["tiles"] else best
    assert scene is not None and scene.tiles is not None
    write, files = float("inf"), {}
    for _ in range(repeats):
        t0 = time.perf_counter()
        files = _parts(scene, "tiles")
        write = min(write, time.perf_counter() - t0)
    return {
        "level": level,
        "tiles": scene.tiles.tiling.count,
        "tiles_seconds": best["tiles"],
        "write_seconds": write,
        "terrain_seconds": best["terrain"],
        "shade_seconds": best["shade"],
        "bytes": {name: len(data) for name, data in files.items()},
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def tiles_table(r: dict) -> str:
    rows = [
        [f"tiles stage, level {r['level']} thick ({r['tiles']:,} tiles)", f"{r['tiles_seconds']:.2f}"],
        ["writing tiles.json and tiles.glb (in memory)", f"{r['write_seconds']:.2f}"],
        [f"terrain stage, level {r['level']}", f"{r['terrain_seconds']:.3f}"],
        [f"shade stage, level {r['level']}", f"{r['shade_seconds']:.3f}"],
    ]  # fmt: skip
    sizes = ", ".join(f"{k} {v / 1e6:.1f} MB" for k, v in r["bytes"].items())
    return f"{text_table(['what', 'seconds'], rows)}\nfiles: {sizes}"


def table(r: dict) -> str:
    w, h = r["size"]
    rows = [
        [f"maps {w} x {h} ({', '.join(r['kinds'])})", f"{r['maps_seconds']:.2f}", f"{r['ns_per_pixel']:.0f} / pixel"],
        [f"terrain stage, level {r['lod']}", f"{r['terrain_seconds']:.3f}", f"{r['ns_per_vertex']:.0f} / vertex"],
        [f"shade stage, level {r['lod']}", f"{r['shade_seconds']:.3f}", ""],
    ]  # fmt: skip
    out = text_table(["what", "seconds", "ns"], rows)
    sizes = ", ".join(f"{k} {v / 1e6:.1f} MB" for k, v in r["bytes"].items())
    return (
        f"{out}\nfiles: {sizes}\npeak resident {r['peak_rss_mib']:.0f} MiB (the guard counts "
        f"{r['estimate_mib']:.0f} MiB for the maps); load average {r['load_average'][0]:.1f}"
    )


def section(size: int = 4096, lod: int = 6, tiles: int = 7, repeats: int = 1) -> dict:
    """The figures (make bench's section), printed and written to results/maps.json."""
    print(f"== maps {size} x {size // 2} beside the planet's stages, --lod {lod} ==", flush=True)
    result = bench(size, lod, repeats)
    print(table(result), end="\n\n", flush=True)
    print(f"== hex tiles, level {tiles}, thick, beside the planet's stages ==", flush=True)
    result["tiles"] = bench_tiles(tiles, repeats)
    print(tiles_table(result["tiles"]), end="\n\n", flush=True)
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=4096, help="map width (height: half)")
    parser.add_argument("--lod", type=int, default=6, help="the planet's level")
    parser.add_argument("--tiles", type=int, default=7, help="the tiles' level")
    parser.add_argument("--repeats", type=int, default=1, help="best of this many")
    args = parser.parse_args()
    section(args.size, args.lod, args.tiles, args.repeats)


if __name__ == "__main__":
    main()
