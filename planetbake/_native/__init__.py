"""The compiled kernels (``kernels.c``): built once at install, loaded through ctypes.

A fresh process loads the shared library in about a millisecond, where numba
costs 0.2 s to import and 0.3 s to set up and load its first cached kernel;
the results are the numba kernels' bits (``tests/test_native.py`` compares
them on random inputs). ``python -m planetbake._native.build`` compiles it
(the Makefile's install step runs it) into this folder, named after a digest
of the source and the flags: a library built from another version of
``kernels.c`` is never loaded.

Which kernels a bake runs (``backend()``): the environment variable
``PLANETBAKE_KERNELS`` says ``native`` (the library must be there),
``numba`` (the reference kernels), or nothing / ``auto``: the library when
it is built, numba otherwise. Both give the same bits.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "kernels.c"
# -ffp-contract=off: no fused multiply-add (GCC contracts by default where the
# target has FMA, aarch64 among them); no -ffast-math: no reassociation.
# -fno-math-errno lets sqrt be one instruction (the result is the same).
CFLAGS = (
    "-O3",
    "-march=native",  # built where it runs; the digest names the CPU (see digest)
    "-std=c11",
    "-fPIC",
    "-shared",
    "-pthread",
    "-ffp-contract=off",
    "-fno-fast-math",
    "-fno-math-errno",
    "-fvisibility=default",
)
LIBS = ("-lm",)
ENV = "PLANETBAKE_KERNELS"
BACKENDS = ("auto", "native", "numba")


class NativeError(RuntimeError):
    """``PLANETBAKE_KERNELS=native`` without a library built from this source."""


def cpu() -> str:
    """The machine and its instruction-set extensions (Linux's cpuinfo flags).

    Part of the digest because of ``-march=native``: a folder copied to
    another CPU finds no library of its own and runs numba until it is built
    there, instead of crashing on an instruction the CPU lacks.
    """
    import platform

    flags = ""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith(("flags", "Features")):
                    flags = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{platform.machine()}:{flags}"


@functools.cache
def digest() -> str:
    """16 hex digits naming the library built from this ``kernels.c`` with ``CFLAGS`` for this CPU."""
    h = hashlib.sha256(SOURCE.read_bytes())
    h.update("\0".join(CFLAGS + LIBS).encode())
    h.update(cpu().encode())
    return h.hexdigest()[:16]


def library_path() -> Path:
    """Where ``build`` puts, and ``library`` looks for, the shared library of this source."""
    return HERE / f"_kernels-{digest()}.so"


_I64 = ctypes.c_int64
_D = ctypes.c_double
_P = ctypes.c_void_p
_INT = ctypes.c_int

# name: (argument types, return type), as kernels.c declares them.
SIGNATURES: dict[str, tuple[tuple[Any, ...], Any]] = {
    "pb_perlin": ((_P, _I64, _P, _P, _INT), _INT),
    "pb_fbm": ((_P, _I64, _P, _P, _P, _I64, _D, _P, _INT), _INT),
    "pb_hetero": ((_P, _I64, _P, _P, _P, _I64, _D, _D, _P, _INT), _INT),
    "pb_ridged": ((_P, _I64, _P, _P, _P, _I64, _D, _D, _D, _P, _INT), _INT),
    "pb_index_range": ((_P, _I64, _I64), _INT),
    "pb_normalize_rows": ((_P, _I64, _P), _INT),
    "pb_face_normals_rows": ((_P, _P, _I64, _P), _INT),
    "pb_soup_rows_f64": ((_P, _P, _I64, _P, _I64, _P, _I64, _P, _P, _P, _INT), _INT),
    "pb_soup_rows_f32": ((_P, _P, _I64, _P, _I64, _P, _I64, _P, _P, _P, _INT), _INT),
    "pb_vertex_normal_sums": ((_P, _I64, _P, _I64, _P), _INT),
    "pb_vertex_normals_rows": ((_P, _I64, _P, _I64, _P, _P), _INT),
    "pb_split_count": ((_P, _I64, _I64, _P), _I64),
    "pb_split": ((_P, _I64, _P, _I64, _P, _P, _P, _P), _INT),
    "pb_nearest_faces": ((_P, _I64, _P, _P, _I64, _P, _P, _D, _P, _P, _P, _D, _P, _P), _INT),
    "pb_throw_darts": (
        (_P, _I64, _I64, _P, _P, _P, _I64, _P, _I64, _P, _I64, _D, _D, _I64, _I64, _P, _P),
        _INT,
    ),
    "pb_admit_darts": (
        (_P, _I64, _P, _I64, _P, _I64, _P, _I64, _I64, _D, _D, _I64, _I64, _P, _P),
        _I64,
    ),
    "pb_locate_faces": ((_P, _I64, _P, _P, _I64, _P), _INT),
    "pb_flat_soup": ((_P, _I64, _D, _P, _P, _P), _I64),
    "pb_hull_faces": ((_P, _I64, _D, _I64, _P), _I64),
    "pb_nearest_distances": ((_P, _I64, _P, _I64, _P, _INT), _INT),
    "pb_plane_gaps": ((_P, _P, _I64, _P, _P, _I64, _P), _INT),
    "pb_radial_gap_max": ((_P, _P, _I64, _P, _I64, _P, _P, _P, _I64, _I64, _P), _INT),
    "pb_face_rows_f32": ((_P, _I64, _I64, _P), _INT),
    "pb_rank_rows": ((_P, _I64, _I64, _P, _P), _I64),
    "pb_palette_rows": ((_P, _I64, _D, _D, _P, _P, _I64, _P, _INT), _INT),
}


@functools.cache
def library() -> ctypes.CDLL | None:
    """The loaded library of this source, or None when it was not built (or cannot load)."""
    path = library_path()
    if not path.is_file():
        return None
    try:
        lib = ctypes.CDLL(str(path))
    except OSError:
        return None
    for name, (args, result) in SIGNATURES.items():
        fn = getattr(lib, name)
        fn.argtypes = args
        fn.restype = result
    return lib


def backend() -> str:
    """``"native"`` or ``"numba"``: the kernels this process runs (see the module docstring)."""
    choice = os.environ.get(ENV, "auto").strip().lower() or "auto"
    if choice not in BACKENDS:
        raise NativeError(f"{ENV}={choice!r}: expected one of {', '.join(BACKENDS)}")
    if choice == "numba":
        return "numba"
    if library() is not None:
        return "native"
    if choice == "native":
        raise NativeError(
            f"{ENV}=native but {library_path().name} is not built: "
            "run `python -m planetbake._native.build`"
        )
    return "numba"


def lib() -> ctypes.CDLL:
    """The library, which ``backend()`` said is there."""
    loaded = library()
    if loaded is None:
        raise NativeError(f"{library_path().name} is not built")
    return loaded


def threads() -> int:
    """Threads a parallel kernel may use: this process's CPUs, or ``set_num_threads``'s."""
    if _threads[0]:
        return _threads[0]
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


_threads = [0]  # 0: every CPU this process may run on


def set_num_threads(n: int) -> None:
    """Limit the parallel kernels to ``n`` threads (0: every CPU); the results do not change."""
    if n < 0:
        raise ValueError(f"threads must be >= 0, got {n}")
    _threads[0] = int(n)


_NUMBA = {
    "noise": "planetbake.noise._kernels",
    "geometry": "planetbake.geometry._kernels",
    "assets": "planetbake.assets._kernels",
    "hull": "planetbake.geometry._hull",
    "terrain": "planetbake.terrain._kernels",
}


def kernels(family: str) -> Any:
    """The kernel module of ``family`` (noise, geometry, assets, hull, terrain) that ``backend()`` chose.

    Both modules have the same functions with the same arguments: the
    ``planetbake._native.<family>`` wrappers, or the numba module.
    """
    from importlib import import_module

    if backend() == "native":
        return import_module(f"planetbake._native.{family}")
    return import_module(_NUMBA[family])
