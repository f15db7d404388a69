"""A file's contents as buffers in order: the bytes of ``b"".join(buffers)``, not joined.

A glb is its JSON header and the scene's own arrays, side by side; joining
them makes one more copy of every array in fresh memory (a 190 MB planet.glb
at --lod 8, 1.5 GB of glb files at --lod 9, where the kernel's page clearing
of that memory was a quarter of the bake's CPU time). A writer may return a
``Parts`` instead of bytes; ``planetbake.output`` writes and hashes it buffer by
buffer, and ``bytes(parts)`` is the joined file wherever bytes are needed.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Iterator
from typing import BinaryIO


class Parts:
    """Immutable: a sequence of bytes or memoryviews of read-only arrays, in file order."""

    __slots__ = ("_buffers", "_size")

    def __init__(self, buffers: Iterable[bytes | memoryview]) -> None:
        views = tuple(b if isinstance(b, bytes) else memoryview(b).cast("B") for b in buffers)
        self._buffers = views
        self._size = sum(len(b) if isinstance(b, bytes) else b.nbytes for b in views)

    def __len__(self) -> int:
        """The file's size in bytes."""
        return self._size

    def __iter__(self) -> Iterator[bytes | memoryview]:
        return iter(self._buffers)

    def __bytes__(self) -> bytes:
        return b"".join(self._buffers)


Payload = bytes | Parts  # what a writer returns for one file


def buffers(data: Payload) -> Iterable[bytes | memoryview]:
    """``data``'s buffers in file order (bytes are one buffer)."""
    return data if isinstance(data, Parts) else (data,)


def write_to(f: BinaryIO, data: Payload) -> None:
    """Write ``data`` to the binary file ``f``, buffer by buffer."""
    for buffer in buffers(data):
        f.write(buffer)


def sha256_hex(data: Payload) -> str:
    """sha256 hex of ``data``'s bytes (hashlib releases the GIL on large buffers)."""
    h = hashlib.sha256()
    for buffer in buffers(data):
        h.update(buffer)
    return h.hexdigest()


def as_bytes(data: Payload) -> bytes:
    """``data`` joined, when bytes are needed (a test, an in-memory consumer)."""
    return data if isinstance(data, bytes) else bytes(data)
