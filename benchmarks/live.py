"""planetbake view's bench: frame time and save-to-screen latency, on the machine named.

1. Frame time at 1280x720 for the default preset (its default LODs, every
   instance shown): ``planetbake view`` on the bake, scripted, drawing as fast
   as it can (``--max-fps 0``), the LODs switching as they do by default and
   pinned at LOD0 (every instance at full detail, the worst case); median and
   95th percentile of the frames' milliseconds, after 3 warm-up frames.
2. Latency from saving the preset (default preset, ``--lod 6``) to the new
   planet on screen: the script saves the file (a new file renamed over the
   old, as editors do) and waits for the rebake to be drawn; the seconds from
   the save to the end of that frame (watch, bake, write, read, upload, draw).

Both run in a fresh ``planetbake view`` under a private Xvfb (started here
when DISPLAY is unset) on Mesa's llvmpipe. Results go to
benchmarks/results/live.json with the CPU and the GL renderer.

Usage: ``.venv/bin/python benchmarks/live.py [--quick]`` (also run by run.py).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import select
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "live.json"
WIDTH, HEIGHT = 1280, 720


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


class Display:
    """DISPLAY as it is, or a private Xvfb for as long as the context lasts."""

    def __enter__(self) -> str:
        self.proc = None
        if os.environ.get("DISPLAY"):
            return os.environ["DISPLAY"]
        xvfb = shutil.which("Xvfb")
        if xvfb is None:
            raise SystemExit("benchmarks/live.py: no DISPLAY and no Xvfb (apt-get install xvfb)")
        read, write = os.pipe()
        self.proc = subprocess.Popen(
            [
                xvfb,
                "-displayfd",
                str(write),
                "-screen",
                "0",
                f"{WIDTH}x{HEIGHT}x24",
                "-nolisten",
                "tcp",
            ],
            pass_fds=(write,),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(write)
        ready, _, _ = select.select([read], [], [], 30)
        number = os.read(read, 64).decode().strip() if ready else ""
        self.pipe = read  # kept open while Xvfb runs: it may write again (SIGPIPE otherwise)
        if not number.isdigit():
            self.proc.kill()
            raise SystemExit("benchmarks/live.py: Xvfb did not start")
        return f":{number}"

    def __exit__(self, *exc) -> None:
        if self.proc is not None:
            self.proc.terminate()
            self.proc.wait(timeout=10)
            os.close(self.pipe)


def _view(display: str, args: list[str], script: str, cwd: Path) -> list[str]:
    (cwd / "bench.txt").write_text(script)
    env = {**os.environ, "DISPLAY": display, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "planetbake",
            "view",
            *args,
            "--script",
            "bench.txt",
            "--max-fps",
            "0",
            "--size",
            f"{WIDTH}x{HEIGHT}",
        ],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
        check=False,
    )
    if proc.returncode != 0:
        raise SystemExit(f"planetbake view failed: {proc.stderr.strip()[-500:]}")
    return proc.stdout.splitlines()


def _field(line: str, key: str) -> str:
    words = line.split()
    return words[words.index(key) + 1]


def frame_times(display: str, work: Path, frames: int) -> dict:
    """Frame milliseconds of the default preset's bake, LODs switching and pinned at 0."""
    subprocess.run(
        [sys.executable, "-m", "planetbake", "build", "--format", "glb", "-o", str(work), "-q"],
        check=True,
        timeout=3600,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    out: dict = {}
    for mode, pin in (("switching", "auto"), ("lod0", "0")):
        script = f"lod {pin}\nframes 3\n" + "stats\n" * frames
        lines = _view(display, [str(work / "default")], script, work)
        stats = [line for line in lines if line.startswith("stats ")]
        ms = sorted(float(_field(s, "ms")) for s in stats)
        out[mode] = {
            "median_ms": statistics.median(ms),
            "p95_ms": ms[min(len(ms) - 1, round(0.95 * (len(ms) - 1)))],
            "frames": len(ms),
            "faces": int(_field(stats[-1], "faces")),
            "instances": int(_field(stats[-1], "instances")),
            "planet_lod": int(_field(stats[-1], "lod")),
        }
        out["gl_renderer"] = next(line[3:] for line in lines if line.startswith("gl "))
    return out


def save_latency(display: str, work: Path, lod: int) -> dict:
    """Seconds from a save of the preset to its new planet drawn, at ``lod``."""
    preset = work / "bench.yaml"
    preset.write_text("description: live bench (the default preset)\nseed: 1\n")
    script = (
        'frames 3\nreplace bench.yaml "seed: 1" "seed: 2"\nreload 100000\n'
        'replace bench.yaml "seed: 2" "seed: 3"\nreload 100000\n'
    )
    lines = _view(
        display, ["bench.yaml", "--lod", str(lod), "-o", str(work / "bakes")], script, work
    )
    shown = [
        float(line.split(", ")[1].split()[0]) for line in lines if line.startswith("reload after ")
    ]
    bakes = [
        float(line.split(" in ")[1].split()[0]) for line in lines if line.startswith("reloaded ")
    ]
    return {"lod": lod, "save_to_screen_s": shown, "bake_s": bakes, "best_s": min(shown)}


def bench_live(quick: bool = False) -> dict:
    """Both measurements, printed and saved to benchmarks/results/live.json."""
    print("== live: planetbake view (frame time at 1280x720; save to screen) ==", flush=True)
    with tempfile.TemporaryDirectory(prefix="planetbake-bench-live-") as tmp, Display() as disp:
        work = Path(tmp)
        results = {
            "machine": {
                "cpu_model": _cpu_model(),
                "cpu_count": os.cpu_count(),
                "python": platform.python_version(),
            },
            "frames": frame_times(disp, work, 10 if quick else 30),
            "latency": save_latency(disp, work, 4 if quick else 6),
        }
    f, lat, m = results["frames"], results["latency"], results["machine"]
    where = f"{m['cpu_model']} ({m['cpu_count']} CPUs), {f['gl_renderer']}"
    for mode in ("switching", "lod0"):
        r = f[mode]
        print(
            f"frame {mode:>9}: median {r['median_ms']:.1f} ms, p95 {r['p95_ms']:.1f} ms "
            f"({r['faces']:,} faces, {r['instances']:,} instances, planet LOD{r['planet_lod']})"
            f" on {where}",
            flush=True,
        )
    print(
        f"save to screen at --lod {lat['lod']}: best {lat['best_s']:.2f} s "
        f"(bakes {', '.join(f'{b:.2f}' for b in lat['bake_s'])} s) on {where}",
        flush=True,
    )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer frames, --lod 4")
    bench_live(parser.parse_args().quick)
