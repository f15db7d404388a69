"""Make examples/live_edit.gif: a live edit recorded by planetbake view's own screenshots.

The viewer runs a script that saves three edits of a preset (a new seed, wilder
terrain, a red desert palette); after each it waits for the rebake and takes
screenshots with the overlay while the camera turns. The PNGs become one GIF.

.venv/bin/python examples/live_edit.py   (needs a display, or Xvfb on PATH)
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

from planetbake.preview.anim import encode_gif

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from live import Display  # noqa: E402  (the bench's private Xvfb)

PRESET = """description: live edit
seed: 3
planet:
  lods: [4, 3, 2]
terrain:
  max_deformation: 0.08
ring: {enabled: false}
"""
EDITS = [
    ("seed: 3", "seed: 11"),
    ("max_deformation: 0.08", "max_deformation: 0.16"),
    ("ring: {enabled: false}", "ring: {enabled: true}"),
]
SHOTS_PER_STATE = 6


def script() -> tuple[str, int]:
    lines, n = ["size 320 240", "frames 2"], 0
    for k in range(len(EDITS) + 1):
        if k:
            old, new = EDITS[k - 1]
            lines += [f'replace p.yaml "{old}" "{new}"', "reload 100000"]
        for _ in range(SHOTS_PER_STATE):
            lines += [f"shot f{n:03d}.png overlay", "orbit 4 0"]
            n += 1
    return "\n".join(lines) + "\n", n


def main() -> None:
    text, count = script()
    with tempfile.TemporaryDirectory() as tmp, Display() as display:
        work = Path(tmp)
        (work / "p.yaml").write_text(PRESET)
        (work / "s.txt").write_text(text)
        env = {**os.environ, "DISPLAY": display, "PYTHONPATH": str(ROOT)}
        subprocess.run(
            [
                sys.executable,
                "-m",
                "planetbake",
                "view",
                "p.yaml",
                "--script",
                "s.txt",
                "--max-fps",
                "0",
            ],
            cwd=work,
            env=env,
            check=True,
            timeout=1800,
        )
        frames = [
            np.asarray(Image.open(work / f"f{i:03d}.png").convert("RGB")) for i in range(count)
        ]
    out = ROOT / "examples" / "live_edit.gif"
    out.write_bytes(encode_gif(frames, fps=4.0))
    print(f"wrote {out} ({out.stat().st_size:,} bytes, {count} frames)")


if __name__ == "__main__":
    main()
