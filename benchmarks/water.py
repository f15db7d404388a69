"""Climate, erosion and water (issue 23) beside a peer and beside the bake itself.

Two figures, at ``--lod L`` (default 8: 655,362 vertices), wall-clock
time.perf_counter, best of ``--repeats``; nothing here asserts a time.

1. Depression filling and flow, the same work on the same cells:
   - planetbake: ``terrain.erosion.flood`` (the sea's shore found, priority-flood
     keyed (level, id) with a pit queue, the receivers on the filled surface) and
     ``terrain.erosion.accumulate`` (one pass in reverse flood order) on the finest
     level's graph and the earthlike preset's altitudes, the graph built beforehand
     (``terrain.erosion.surface``, its seconds given apart);
   - fastscapelib 0.3.0 (C++, PyPI), the peer: a ``RasterGrid`` of the same cell
     count (an equirect grid of the same height function; the sea's cells and the
     grid's border its base levels, ``NodeStatus.FIXED_VALUE``, 8 neighbours),
     ``FlowGraph([PFloodSinkResolver(), SingleFlowRouter()])``: ``update_routes``
     (priority-flood and steepest descent) and ``accumulate``. Its ``TriMesh`` would
     take the very triangles, but building one of 655,362 vertices ran over three
     minutes here (not its flow: its set-up), so the grid stands in; its
     ``HealpixGrid`` is not in the PyPI wheel.
   richdem has no wheel for this Python and pysheds' accumulation fails under
   numpy 2.4 (the project's pin), so neither runs here.
   Ratios are peer / planetbake (> 1: planetbake is faster).
2. The whole of it in a bake: the earthlike preset with ``climate`` (on in
   earthlike), ``erosion`` (defaults) and ``rivers`` (defaults) against the same
   preset with all three off (and its layers' ``biomes``, which need a climate): in
   this process at one level ``L`` (its ocean, decorations and clouds as they are),
   each stage's seconds (``planetbake.bake``'s stage callback, no files written) and
   the three stages' sum against the whole bake without them; and as fresh
   processes, ``planetbake build --lod L`` (four LODs, every file written), the
   wall time of each (issue 23's goal: the three stages' cost below the bake's).

    python benchmarks/water.py [--lod 8] [--repeats 1]   # prints, writes results/water.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from tables import text_table

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "water.json"
ROOT = HERE.parent


def _best(fn, repeats: int) -> tuple[float, Any]:
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def preset_text(lod: int | None, water: bool) -> str:
    """earthlike's text (at one level ``lod``, or its own levels for None): with
    erosion and rivers (defaults) beside its climate, or without the climate (and the
    layers' ``biomes``, which need one)."""
    text = (ROOT / "planetbake" / "presets" / "earthlike.yaml").read_text()
    assert "lods: [6, 5, 4, 3]" in text and "\nclimate:" in text
    if lod is not None:
        text = text.replace("lods: [6, 5, 4, 3]", f"lods: [{lod}]")
    if water:
        return text + "erosion: {}\nrivers: {}\n"
    lines = text.splitlines(keepends=True)
    start = next(i for i, line in enumerate(lines) if line.startswith("climate:"))
    end = next(i for i in range(start + 1, len(lines)) if not lines[i].startswith(" "))
    return re.sub(r", biomes: \[[^\]]*\]", "", "".join(lines[:start] + lines[end:]))


def _preset(lod: int, water: bool):
    from planetbake.preset.loader import load_preset_text

    return load_preset_text(preset_text(lod, water), "earthlike.yaml")


def flow_figures(lod: int, repeats: int) -> dict:
    """Section 1 of the module's docstring."""
    import fastscapelib as fs

    from planetbake.geometry.icosphere import icosphere_levels
    from planetbake.geometry.projection import equirect_dirs
    from planetbake.pipeline import sea_altitude
    from planetbake.terrain.erosion import accumulate, flood, surface
    from planetbake.terrain.height import altitudes, heights

    preset = _preset(lod, water=False)
    sphere = icosphere_levels([lod])[lod]
    terrain = preset.terrain.params(preset.textures)
    alt = altitudes(heights(sphere.vertices, terrain, preset.seed), preset.planet.radius, terrain)
    sea = sea_altitude(preset.planet.radius, terrain)
    n = len(alt)

    graph_s, s = _best(lambda: surface(sphere.vertices, sphere.faces), repeats)
    ones = np.ones(n)
    pb_flood_s, flow = _best(lambda: flood(s, alt, sea), repeats)
    pb_acc_s, _ = _best(lambda: accumulate(flow, ones), repeats)

    # the peer's raster: an equirect grid of about n cells, the same height function
    w = int(round((2 * n) ** 0.5))
    h = max(1, n // w)
    dirs = equirect_dirs(w, h, 0, h).reshape(-1, 3)
    grid_alt = altitudes(heights(dirs, terrain, preset.seed), preset.planet.radius, terrain)
    grid_alt = grid_alt.reshape(h, w)
    sea_cells = {
        (int(i), int(j)): fs.NodeStatus.FIXED_VALUE for i, j in np.argwhere(grid_alt <= sea)
    }
    grid = fs.RasterGrid([h, w], [1.0, 1.0], fs.NodeStatus.FIXED_VALUE, sea_cells)
    rgraph = fs.FlowGraph(grid, [fs.PFloodSinkResolver(), fs.SingleFlowRouter()])
    grid_ones = np.ones((h, w))
    fs_grid_route_s, _ = _best(lambda: rgraph.update_routes(grid_alt), repeats)
    fs_grid_acc_s, _ = _best(lambda: rgraph.accumulate(grid_ones), repeats)

    return {
        "lod": lod,
        "vertices": n,
        "land_share": float((alt > sea).mean()),
        "graph_seconds": graph_s,
        "planetbake_flood_seconds": pb_flood_s,
        "planetbake_accumulate_seconds": pb_acc_s,
        "grid_cells": h * w,
        "fastscapelib_grid_route_seconds": fs_grid_route_s,
        "fastscapelib_grid_accumulate_seconds": fs_grid_acc_s,
        "fastscapelib": metadata.version("fastscapelib"),
    }


def bake_figures(lod: int, repeats: int) -> dict:
    """Section 2 of the module's docstring: in this process, one level, the stages;
    and ``planetbake build --lod L`` of both presets as fresh processes (four LODs,
    every file written: what a user waits for), wall time and peak memory."""
    from planetbake.pipeline import bake

    out: dict[str, dict[str, float]] = {}
    for name, water in (("without", False), ("with", True)):
        preset = _preset(lod, water)
        best: dict[str, float] = {}
        for _ in range(repeats):
            stages: dict[str, float] = {}
            t0 = time.perf_counter()
            bake(preset, lambda stage, seconds, st=stages: st.__setitem__(stage, seconds))
            stages["total"] = time.perf_counter() - t0
            best = stages if not best or stages["total"] < best["total"] else best
        out[name] = best
    added = sum(out["with"].get(k, 0.0) for k in ("climate", "erosion", "rivers"))
    fresh: dict[str, dict[str, float]] = {}
    planetbake = Path(sys.executable).with_name("planetbake")
    with tempfile.TemporaryDirectory() as tmp:
        for name, water in (("without", False), ("with", True)):
            path = Path(tmp) / f"earthlike_{name}.yaml"
            path.write_text(preset_text(None, water))
            best_s = float("inf")
            for _ in range(repeats):
                t0 = time.perf_counter()
                cmd = [str(planetbake), "build", str(path), "--lod", str(lod), "-q", "-o", tmp]
                subprocess.run(cmd, check=True)
                best_s = min(best_s, time.perf_counter() - t0)
            fresh[name] = {"seconds": best_s}
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {
        "lod": lod,
        "stages": out,
        "added_seconds": added,
        "without_seconds": out["without"]["total"],
        "build": fresh,
        "build_peak_rss_mib_max": peak,
    }


def table(r: dict) -> str:
    f, b = r["flow"], r["bake"]
    pb = f["planetbake_flood_seconds"] + f["planetbake_accumulate_seconds"]
    grid = f["fastscapelib_grid_route_seconds"] + f["fastscapelib_grid_accumulate_seconds"]
    rows = [
        [f"planetbake flood + accumulate, level {f['lod']} graph", f"{pb:.3f}", "1.00"],
        [f"fastscapelib RasterGrid ({f['grid_cells']:,} cells)", f"{grid:.3f}", f"{grid / pb:.2f}"],
    ]  # fmt: skip
    out = text_table(["depression filling and flow", "seconds", "peer / planetbake"], rows)
    w, wo = b["stages"]["with"], b["stages"]["without"]
    rows2 = [[k, f"{wo.get(k, 0.0):.3f}", f"{w.get(k, 0.0):.3f}"] for k in w if k != "total"]
    rows2.append(["whole bake", f"{wo['total']:.3f}", f"{w['total']:.3f}"])
    out2 = text_table([f"stage (earthlike, --lod {b['lod']})", "without", "with"], rows2)
    return (
        f"{out}\n(planetbake's graph built once beforehand: {f['graph_seconds']:.3f} s; "
        f"fastscapelib {f['fastscapelib']})\n\n{out2}\nclimate + erosion + rivers: "
        f"{b['added_seconds']:.2f} s against the bake without them, {b['without_seconds']:.2f} s\n"
        f"`planetbake build --lod {b['lod']}` (fresh processes, files written): "
        f"{b['build']['without']['seconds']:.2f} s without, {b['build']['with']['seconds']:.2f} s "
        f"with climate, erosion and rivers"
    )


def section(lod: int = 8, repeats: int = 1) -> dict:
    """Both figures (make bench's section), printed."""
    print(f"== climate, erosion and water, --lod {lod}, beside fastscapelib ==", flush=True)
    result = {
        "flow": flow_figures(lod, repeats),
        "bake": bake_figures(lod, repeats),
        "load_average": list(os.getloadavg()),
        "date": datetime.date.today().isoformat(),
    }
    print(table(result), end="\n\n", flush=True)
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lod", type=int, default=8, help="the planet's level")
    parser.add_argument("--repeats", type=int, default=1, help="best of this many")
    args = parser.parse_args()
    section(args.lod, args.repeats)


if __name__ == "__main__":
    main()
