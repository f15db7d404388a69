"""Compile ``kernels.c`` into this folder: ``python -m planetbake._native.build``.

The Makefile's install step runs it after ``pip install``. It needs a C
compiler (``CC``, else ``cc``); without one it says so and exits 1, and the
bakes run the numba kernels instead (same bits, slower to start). The library
is written to a temporary name and renamed, so a concurrent bake never loads
half a file; libraries of other versions of the source are removed.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from . import CFLAGS, HERE, LIBS, SOURCE, library_path


def compiler() -> list[str] | None:
    """The C compiler command: ``$CC`` or ``cc`` / ``gcc`` on the PATH."""
    if os.environ.get("CC"):
        return shlex.split(os.environ["CC"])
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return [found]
    return None


def build(force: bool = False) -> Path:
    """Compile the library unless it is there; its path. CalledProcessError on a failed compile."""
    target = library_path()
    if target.is_file() and not force:
        return target
    cc = compiler()
    if cc is None:
        raise FileNotFoundError("no C compiler (set CC, or install gcc)")
    fd, tmp = tempfile.mkstemp(prefix=".kernels-", suffix=".so", dir=HERE)
    os.close(fd)
    try:
        subprocess.run([*cc, *CFLAGS, "-o", tmp, str(SOURCE), *LIBS], check=True)
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    for old in HERE.glob("_kernels-*.so"):
        if old != target:
            old.unlink(missing_ok=True)
    return target


def main() -> int:
    try:
        path = build(force="--force" in sys.argv[1:])
    except (FileNotFoundError, subprocess.CalledProcessError) as exc:
        print(f"planetbake: native kernels not built ({exc}); numba runs them", file=sys.stderr)
        return 1
    print(f"planetbake: native kernels in {path.relative_to(HERE.parents[1])}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
