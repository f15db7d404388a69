"""Probe for the preview renderer's OpenGL: exit 0 and name the renderer, or exit 1
with the reason in one line. Used by `make test` to install EGL and Mesa only
when they are missing."""

from __future__ import annotations

import sys

from planetbake.preview.context import GLUnavailableError, create_context


def main() -> int:
    try:
        ctx = create_context()
    except GLUnavailableError as exc:
        print(f"gl_probe: {exc}", file=sys.stderr)
        return 1
    print(f"OpenGL {ctx.version_code / 100:.1f} through EGL: {ctx.info['GL_RENDERER']}")
    ctx.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
