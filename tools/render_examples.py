"""Render a preview of every built-in preset (and the embedded default) into a folder.

    .venv/bin/python tools/render_examples.py [OUT_DIR] [--size N]

Bakes each preset at its own levels of detail (glb only) into a temporary folder,
renders it from the written planet.glb and writes OUT_DIR/<name>.png (default
examples/, 320 pixels), and the close-ups of CLOSEUPS as OUT_DIR/<name>_closeup.png,
and the worlds of EXTRAS: a built-in baked with more output (`output.tiles`,
`output.maps`) whose tiles.glb is rendered and whose maps are copied as they were
written (OUT_DIR/<name>_tiles.png, OUT_DIR/<name>_<kind>.png); then prints a Markdown
table for the README. Needs OpenGL through EGL, like `planetbake preview`.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from planetbake.commands import bake_command, list_presets
from planetbake.images import encode_png
from planetbake.preset.loader import builtin_path
from planetbake.preview import PreviewOptions, Renderer, load_scene, render_still

# Close-ups for the README's gallery: preset -> the camera (yaw, pitch in degrees,
# distance in scene units) over a spot worth seeing, and the image size. earthlike's
# looks down on a river running through taiga to the sea, beside a rocky ridge.
CLOSEUPS = {"earthlike": ((82.6, -47.4, 1.3), (640, 400))}

# The gallery's hex planet and maps (issue 24): earthlike with thick tiles at level 4
# (2,562 tiles, prisms stepped by altitude) and its equirect height (16-bit) and
# normal maps at 512 x 256, appended to the built-in's own preset text.
EXTRAS = {
    "earthlike": "output:\n"
    "  tiles: {level: 4, style: thick}\n"
    "  maps: {kinds: [height, normal], projection: equirect, size: 512}\n"
}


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
            scene = load_scene(report["folder"])
            image = render_still(scene, options, r)
            (out / f"{name}.png").write_bytes(encode_png(image))
            print(f"wrote {out / name}.png", file=sys.stderr)
            if name in CLOSEUPS:
                (yaw, pitch, distance), (w, h) = CLOSEUPS[name]
                view = PreviewOptions(w, h, yaw=yaw, pitch=pitch, distance=distance, fov=25.0)
                image = render_still(scene, view, r)
                (out / f"{name}_closeup.png").write_bytes(encode_png(image))
                print(f"wrote {out / name}_closeup.png", file=sys.stderr)
        for name, output in EXTRAS.items():
            preset = Path(tmp) / "extra" / f"{name}.yaml"
            preset.parent.mkdir(exist_ok=True)
            preset.write_text(builtin_path(name).read_text() + output)
            report = bake_command(str(preset), None, str(preset.parent), formats=("glb",))
            folder = Path(report["folder"])
            image = render_still(load_scene(folder / "tiles.glb"), options, r)
            (out / f"{name}_tiles.png").write_bytes(encode_png(image))
            print(f"wrote {out / name}_tiles.png", file=sys.stderr)
            for png in sorted((folder / "maps").glob("*.png")):
                shutil.copyfile(png, out / f"{name}_{png.name}")
                print(f"wrote {out / name}_{png.name}", file=sys.stderr)
    print("| preset | preview |\n|---|---|")
    for row in rows:
        print(f"| `{row['name']}` | ![{row['name']}]({out.name}/{row['name']}.png) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
