"""Render a preview of every built-in preset (and the embedded default) into a folder.

    .venv/bin/python tools/render_examples.py [OUT_DIR] [--size N]

Bakes each preset at its own levels of detail (glb only) into a temporary folder,
renders it from the written planet.glb and writes OUT_DIR/<name>.png (default
examples/, 320 pixels), then prints a Markdown table for the README. Needs
OpenGL through EGL, like `planetbake preview`.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from planetbake.commands import bake_command, list_presets
from planetbake.images import encode_png
from planetbake.preview import PreviewOptions, Renderer, load_scene, render_still


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="examples")
    parser.add_argument("--size", type=int, default=320)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    options = PreviewOptions(width=args.size, height=args.size)
    rows = list_presets()
    with tempfile.TemporaryDirectory(prefix="planetbake-examples-") as tmp, Renderer() as r:
        for row in rows:
            name = row["name"]
            preset = None if name == "default" else name
            report = bake_command(None, preset, tmp, formats=("glb",))
            image = render_still(load_scene(report["folder"]), options, r)
            (out / f"{name}.png").write_bytes(encode_png(image))
            print(f"wrote {out / name}.png", file=sys.stderr)
    print("| preset | preview |\n|---|---|")
    for row in rows:
        print(f"| `{row['name']}` | ![{row['name']}]({out.name}/{row['name']}.png) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
