"""Catalogue throughput: jobs per minute of one catalogue on each executor.

The catalogue: the built-in presets earthlike and desert x seeds 1..8 at --lod 5
(16 jobs, each preset's own formats: glb, usdc and the per-LOD and per-asset
files). Each executor bakes it into a fresh folder, after one warm-up bake in
this process and in no other (so pool and Dask workers pay their imports and
kernel loads inside the timing, as a real run does):

- sequential: the ``serial`` executor, one job after the other in this process;
- pool: the ``local`` process pool (one worker per CPU, within memory);
- dask: a ``LocalCluster`` on 127.0.0.1 (one single-threaded worker process per
  CPU), started before the timing, through ``--scheduler``'s code path.

Per-job overhead: what the catalogue adds to a bare ``bake`` + ``write_outputs``
of the same job, (sequential wall - the jobs' own seconds) / jobs; and a resume
pass over the finished catalogue (every job verified against its manifest and
skipped), seconds per job. Ratios are jobs per minute of an executor over the
sequential figure (> 1: faster). Wall-clock time.perf_counter, one run each;
nothing here asserts a time.

    python benchmarks/catalogue.py          # prints the table; run.py stores it
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import textwrap
import time
from pathlib import Path

CATALOGUE = """\
name: bench
presets: [earthlike, desert]
seeds: {start: 1, count: 8}
lod: 5
"""


def _run(path: Path, out: Path, executor: str, **kw) -> tuple[float, dict]:
    from planetbake.catalogue import run_catalogue

    t0 = time.perf_counter()
    summary = run_catalogue(path, out, executor=executor, pictures=False, **kw)
    wall = time.perf_counter() - t0
    assert summary["exit_status"] == 0, [r["message"] for r in summary["results"]]
    return wall, summary


def bench_catalogue() -> dict:
    """The figures above, as a dict (jobs, seconds, jobs per minute, ratios)."""
    import planetbake
    from planetbake.catalogue import expand

    tmp = Path(tempfile.mkdtemp(prefix="planetbake-bench-catalogue-"))
    try:
        path = tmp / "catalogue.yaml"
        path.write_text(textwrap.dedent(CATALOGUE))
        t0 = time.perf_counter()
        _, jobs = expand(path)
        expand_seconds = time.perf_counter() - t0
        warm = jobs[0].to_preset()
        planetbake.write_outputs(planetbake.bake(warm), warm, tmp / "warm")
        cpus = os.cpu_count() or 1
        figures: dict = {
            "jobs": len(jobs),
            "lod": 5,
            "cpus": cpus,
            "expand_seconds": round(expand_seconds, 3),
        }
        wall, summary = _run(path, tmp / "sequential", "serial")
        own = sum(r["seconds"] for r in summary["results"])
        figures["sequential"] = {"seconds": round(wall, 2)}
        print(f"sequential {wall:.1f} s", flush=True)
        figures["overhead_per_job_seconds"] = round((wall - own) / len(jobs), 4)
        figures["overhead_share"] = round((wall - own) / wall, 4)
        t0 = time.perf_counter()
        _, resumed = _run(path, tmp / "sequential", "serial")
        assert resumed["skipped"] == len(jobs)
        figures["resume_check_per_job_seconds"] = round((time.perf_counter() - t0) / len(jobs), 4)
        wall, summary = _run(path, tmp / "pool", "local")
        figures["pool"] = {"seconds": round(wall, 2), "peak_running": summary["peak_running"]}
        print(f"pool {wall:.1f} s", flush=True)
        from distributed import LocalCluster

        with LocalCluster(
            n_workers=cpus,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster:
            wall, _ = _run(path, tmp / "dask", "dask", scheduler=cluster.scheduler_address)
        figures["dask"] = {"seconds": round(wall, 2)}
        base = None
        for name in ("sequential", "pool", "dask"):
            per_minute = 60 * len(jobs) / figures[name]["seconds"]
            base = base or per_minute
            figures[name]["jobs_per_minute"] = round(per_minute, 2)
            figures[name]["ratio_to_sequential"] = round(per_minute / base, 3)
        return figures
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def text(figures: dict) -> str:
    rows = [f"{'executor':<12}{'seconds':>10}{'jobs/min':>10}{'ratio':>8}"]
    for name in ("sequential", "pool", "dask"):
        f = figures[name]
        rows.append(
            f"{name:<12}{f['seconds']:>10.1f}{f['jobs_per_minute']:>10.1f}"
            f"{f['ratio_to_sequential']:>8.2f}"
        )
    rows.append(
        f"{figures['jobs']} jobs at --lod {figures['lod']} on {figures['cpus']} CPUs; "
        f"overhead {1000 * figures['overhead_per_job_seconds']:.0f} ms per job "
        f"({100 * figures['overhead_share']:.1f} % of sequential), resume check "
        f"{1000 * figures['resume_check_per_job_seconds']:.0f} ms per job, "
        f"expansion {1000 * figures['expand_seconds']:.0f} ms"
    )
    return "\n".join(rows)


def section() -> dict:
    """run.py's section: print the table, return the figures for latest.json."""
    print("== catalogue: 2 presets x 8 seeds at --lod 5, per executor ==", flush=True)
    figures = bench_catalogue()
    print(text(figures), end="\n\n", flush=True)
    return figures


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    section()
