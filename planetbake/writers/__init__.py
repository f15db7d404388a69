"""Writers turn a Scene into bytes per file; only ``planetbake.output`` touches disk.

Registry: each format module calls ``register(name, fn)`` once. A writer is
``fn(scene, stem) -> dict[file name, bytes]`` (one file for .glb, two for
.gltf + .bin). Adding a format means adding one module and one import below.

A format may also register ``prepare(scene)``: what its writer loads on first
use (usd-core, the meshopt codec), loaded by ``prepare`` on the calling thread
before the writers run side by side. Loading a shared library on one thread
while another runs Python can deadlock: dlopen's loader lock against the GIL
(seen: pxr's static initialisers waiting for the GIL while numpy, holding it,
called backtrace(), which dlopens libgcc_s on first use).
"""

from __future__ import annotations

from collections.abc import Callable

from ..scene import Scene

Writer = Callable[[Scene, str], dict[str, bytes]]
Prepare = Callable[[Scene], None]

WRITERS: dict[str, Writer] = {}
PREPARE: dict[str, Prepare] = {}


def register(name: str, fn: Writer, prepare: Prepare | None = None) -> None:
    """Make ``fn`` the writer for format ``name`` (``prepare``: what it loads first)."""
    WRITERS[name] = fn
    if prepare is not None:
        PREPARE[name] = prepare


def prepare(formats: tuple[str, ...] | list[str], scene: Scene) -> None:
    """Load what the writers of ``formats`` need for ``scene``, on this thread."""
    for fmt in dict.fromkeys(formats):
        if fmt in PREPARE:
            PREPARE[fmt](scene)


def write(fmt: str, scene: Scene, stem: str) -> dict[str, bytes]:
    """The files of ``scene`` in format ``fmt``, named after ``stem``."""
    return WRITERS[fmt](scene, stem)


from . import gltf  # noqa: E402,F401  (registers glb and gltf)
from . import usd as usd  # noqa: E402,F401  (registers usda, usdc, usdz)
