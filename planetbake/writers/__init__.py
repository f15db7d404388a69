"""Writers turn a Scene into bytes per file; only ``planetbake.output`` touches disk.

Registry: each format module calls ``register(name, fn)`` once. A writer is
``fn(scene, stem) -> dict[file name, bytes]`` (one file for .glb, two for
.gltf + .bin). Adding a format means adding one module and one import below.
"""

from __future__ import annotations

from collections.abc import Callable

from ..scene import Scene

Writer = Callable[[Scene, str], dict[str, bytes]]

WRITERS: dict[str, Writer] = {}


def register(name: str, fn: Writer) -> None:
    """Make ``fn`` the writer for format ``name``."""
    WRITERS[name] = fn


def write(fmt: str, scene: Scene, stem: str) -> dict[str, bytes]:
    """The files of ``scene`` in format ``fmt``, named after ``stem``."""
    return WRITERS[fmt](scene, stem)


from . import gltf  # noqa: E402,F401  (registers glb and gltf)
from . import usd as usd  # noqa: E402,F401  (registers usda, usdc, usdz)
