"""The one guarded way in for every file planetbake reads.

Presets, textures, glTF files and their buffers, manifests and USD layers all
come through :func:`read_bytes`: the path is resolved (symlinks included) and
checked against the folder it must stay in, the file is opened once, checked
to be a regular file on the open descriptor (no FIFO, device or folder can
hang or flood the process), and read with a byte bound. The bytes returned
are the bytes that were checked: nothing re-opens the path afterwards, so a
file swapped between a check and a use cannot slip in.

:func:`parse_json` is ``json.loads`` with a nesting-depth limit and NaN and
Infinity refused; :func:`clip` shortens any value quoted in a message.
"""

from __future__ import annotations

import json
import os
import re
import stat
from pathlib import Path
from typing import Any, BinaryIO

from .errors import InputError

MiB = 1 << 20

# Default byte bounds per kind of file; callers pass their own where they know better.
LIMITS: dict[str, int] = {
    "preset": 1 * MiB,  # a preset is a page of YAML; 1 MiB is a thousand pages
    "texture": 64 * MiB,
    "map": 512 * MiB,  # a terrain map layer's PNG: 16384 x 8192 16-bit grey is 256 MiB raw
    "json": 64 * MiB,  # a .gltf's JSON or a manifest
    "gltf": 4096 * MiB,  # glb's length field is 32 bits; the reader's budget bounds memory
    "usd": 4096 * MiB,
    "tiles": 256 * MiB,  # tiles.json: a level-7 tiling (the largest) is about 60 MB
}
MAX_JSON_DEPTH = 64
# POSIX's O_NONBLOCK, 0 where the platform has none (Windows)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)


class UnsafeInputError(InputError):
    """A file that cannot be read safely: not regular, too large, outside its folder.

    ``reason`` is the sentence without the path, for callers that put the path
    (and a line, a key or a JSON pointer) in front in their own error type.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


def clip(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to about ``limit`` characters, for error messages."""
    if isinstance(value, str | bytes) and len(value) > 4 * limit:
        value = value[: 4 * limit]  # never build the repr of a 10 MB string
    elif isinstance(value, list | tuple | dict | set) and len(value) > limit:
        return f"<{type(value).__name__} of {len(value):,} items>"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def inside(path: Path, root: Path) -> bool:
    """Whether ``path`` resolved (symlinks followed) lies in ``root`` resolved."""
    return Path(os.path.realpath(path)).is_relative_to(Path(os.path.realpath(root)))


def _open_checked(
    path: str | Path, limit: int, root: str | Path | None, shown: str | None, root_name: str | None
) -> tuple[int, os.stat_result, str]:
    """(descriptor, its stat, the name for messages) of the regular file at ``path``,
    opened non-blocking after the folder rule; the caller closes the descriptor."""
    shown = str(path) if shown is None else shown
    if "\x00" in str(path):
        raise UnsafeInputError(clip(shown), "the path holds a NUL character")
    real = os.path.realpath(path)
    if root is not None and not Path(real).is_relative_to(os.path.realpath(root)):
        raise UnsafeInputError(shown, f"resolves outside {root_name or repr(str(root) or '.')}")
    if not _NONBLOCK:
        # No O_NONBLOCK (Windows): refuse what is not a regular file before opening it,
        # as opening could wait; the descriptor's own check below still holds.
        try:
            mode = os.stat(real).st_mode
        except OSError:
            mode = stat.S_IFREG  # the open below says what is wrong
        if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            raise UnsafeInputError(shown, "is not a regular file (a device, FIFO or socket)")
    try:
        # O_NONBLOCK: opening a FIFO with no writer must not wait; it is refused just below.
        fd = os.open(real, os.O_RDONLY | _NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise UnsafeInputError(shown, "no such file") from None
    except IsADirectoryError:
        raise UnsafeInputError(shown, "is a folder, not a file") from None
    except OSError as exc:
        raise UnsafeInputError(shown, f"cannot be read: {exc.strerror}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise UnsafeInputError(shown, "is a folder, not a file")
        if not stat.S_ISREG(info.st_mode):
            raise UnsafeInputError(shown, "is not a regular file (a device, FIFO or socket)")
        if info.st_size > limit:
            raise UnsafeInputError(
                shown, f"is {_size(info.st_size)}, over the {_size(limit)} limit"
            )
    except BaseException:
        os.close(fd)
        raise
    return fd, info, shown


def check_file(
    path: str | Path,
    *,
    limit: int,
    root: str | Path | None = None,
    shown: str | None = None,
    root_name: str | None = None,
) -> int:
    """:func:`read_bytes`' rules without reading: the size in bytes of the regular
    file at ``path``, for files another library opens itself (USD layers, which
    pxr reads). ``shown`` and ``root_name`` name the path and the folder in messages."""
    fd, info, _ = _open_checked(path, limit, root, shown, root_name)
    os.close(fd)
    return info.st_size


def open_checked(
    path: str | Path,
    *,
    limit: int,
    root: str | Path | None = None,
    shown: str | None = None,
    root_name: str | None = None,
) -> tuple[BinaryIO, int]:
    """:func:`read_bytes`' rules, for a caller that streams the file (the server's
    responses): (the file opened for reading, its size in bytes when checked). The
    caller closes the file and reads no more than the size (the file may grow)."""
    fd, info, _ = _open_checked(path, limit, root, shown, root_name)
    try:
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb", buffering=0), info.st_size
    except BaseException:
        os.close(fd)
        raise


def read_bytes(
    path: str | Path,
    *,
    limit: int,
    root: str | Path | None = None,
    shown: str | None = None,
    root_name: str | None = None,
) -> bytes:
    """The bytes of the regular file at ``path``, at most ``limit`` of them.

    ``root``: when given, the path with every symlink resolved must lie inside
    it. Raises UnsafeInputError (a bad-input error, exit status 2) for a
    missing or unreadable file, a folder, FIFO, socket or device, a file over
    ``limit`` bytes, or one outside ``root``; the message names the path as given
    (or as ``shown``) and the folder as ``root_name``.
    """
    fd, _, shown = _open_checked(path, limit, root, shown, root_name)
    try:
        os.set_blocking(fd, True)
        chunks: list[bytes] = []
        total = 0
        while total <= limit:  # the file may grow after fstat: the bound holds on what is read
            chunk = os.read(fd, min(limit + 1 - total, 16 * MiB))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise UnsafeInputError(shown, f"is over the {_size(limit)} limit")
        return b"".join(chunks)
    except OSError as exc:
        raise UnsafeInputError(shown, f"cannot be read: {exc.strerror}") from None
    finally:
        os.close(fd)


def _size(n: int) -> str:
    return f"{n / MiB:,.1f} MiB" if n >= MiB else f"{n:,} bytes"


_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)


def json_depth(data: bytes) -> int:
    """The deepest nesting of arrays and objects in JSON ``data`` (strings ignored)."""
    import numpy as np

    skeleton = np.frombuffer(_STRING.sub(b'""', data), dtype=np.uint8)
    step = np.isin(skeleton, (ord("["), ord("{"))).astype(np.int32)
    step -= np.isin(skeleton, (ord("]"), ord("}")))
    return int(np.cumsum(step).max(initial=0))


def _reject_constant(name: str) -> None:
    raise ValueError(f"{name} is not valid JSON")


def parse_json(data: bytes, *, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """The JSON value in UTF-8 ``data``; ValueError for bad JSON, NaN, Infinity or deep nesting.

    The depth is measured before parsing, so nesting that would exhaust
    Python's recursion never reaches the parser.
    """
    depth = json_depth(data)
    if depth > max_depth:
        raise ValueError(f"nests {depth} levels deep, over the limit of {max_depth}")
    try:
        return json.loads(data.decode("utf-8"), parse_constant=_reject_constant)
    except UnicodeDecodeError as exc:
        raise ValueError(f"is not UTF-8: {exc.reason}") from None
    except RecursionError:  # unreachable below the depth limit; kept as a last guard
        raise ValueError("nests too deeply") from None
