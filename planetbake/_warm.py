"""Fill numba's kernel cache at install time: ``python -m planetbake._warm``.

Bakes run the C kernels (planetbake/_native) when they are built; numba's
kernels are their reference in the tests, and what a bake runs where no C
compiler was found. The Makefile runs this once for ``make test`` and
``make bench`` (and for ``make demo`` when the C build failed), so the first
numba use on a fresh machine loads every kernel from the cache (about 0.1 s
each) instead of compiling it (about 20 s in all on a 2-core machine). The
bakes below run with ``PLANETBAKE_KERNELS=numba``, whatever is built.

What it runs is small bakes, not a list of signatures: every built-in preset
and the embedded default at a low level, and the default with smooth shading
(the one path no built-in takes), so the kernels see exactly the argument
types a real bake passes them, whatever the pipeline's code does; then the USD
writer's arrays of each bake's meshes (``writers.usd.prepare_mesh``, which runs
the welding, per-face and indexing kernels without pxr). Nothing is
written to disk but the cache itself. A cache that cannot be written (a
read-only install) makes this a slow no-op, never an error.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator

WARM_LEVEL = 5  # finest planet level of the warm-ups: 20,480 faces, above COMPILED_MIN_ROWS


def warm_presets() -> Iterator[tuple[str, object]]:
    """(name, Preset) of every bake the warm-up runs, at ``WARM_LEVEL``."""
    from .preset import Preset, builtin_names, builtin_path, load_preset
    from .preset.loader import with_overrides

    yield "default", with_overrides(Preset(), lod=WARM_LEVEL)
    for name in builtin_names():
        yield name, with_overrides(load_preset(builtin_path(name)), lod=WARM_LEVEL)
    data = Preset().canonical()
    data["planet"] = {**data["planet"], "shading": "smooth", "lods": [WARM_LEVEL]}
    data["ocean"] = {**data["ocean"], "shading": "smooth"}
    data["palette"] = {**data["palette"], "per_face": False}
    yield "default-smooth", Preset.model_validate(data)


@contextlib.contextmanager
def numba_kernels() -> Iterator[None]:
    """``PLANETBAKE_KERNELS=numba`` inside, the variable as it was after."""
    from ._native import ENV

    before = os.environ.get(ENV)
    os.environ[ENV] = "numba"
    try:
        yield
    finally:
        if before is None:
            del os.environ[ENV]
        else:
            os.environ[ENV] = before


def warm(verbose: bool = False) -> float:
    """Bake every warm-up preset in memory (no files) on the numba kernels, and make
    the USD writer's arrays of every mesh (``prepare_mesh``: numpy and the kernels
    that weld, find per-face rows and index primvars; no pxr, no file); the seconds taken."""
    from .pipeline import bake
    from .writers.usd import asset_nodes, prepare_mesh

    t0 = time.perf_counter()
    with numba_kernels():
        for name, preset in warm_presets():
            t = time.perf_counter()
            scene = bake(preset)  # type: ignore[arg-type]
            for node in asset_nodes(scene):
                for mesh in node.chain:
                    prepare_mesh(mesh)
            if verbose:
                print(f"  kernels for {name:<16} {time.perf_counter() - t:6.2f} s", file=sys.stderr)
    return time.perf_counter() - t0


def main() -> int:
    seconds = warm(verbose="-v" in sys.argv[1:])
    print(f"planetbake: numba kernel cache filled in {seconds:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
