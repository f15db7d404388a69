"""Numba compilation with an on-disk cache that may be missing or read-only.

``jit`` is ``numba.njit(cache=True)``: the machine code lands beside the
source (``__pycache__/*.nbi, *.nbc``, or ``NUMBA_CACHE_DIR``) and later
processes load it instead of compiling (about 0.1 s instead of seconds). When
no cache directory can be written (a read-only install, no home directory)
numba refuses ``cache=True`` outright; the kernel is then compiled in memory in
every process instead, which is slower to start but gives the same bits. A
cache entry that cannot be read (truncated, garbled) or written counts as a
miss rather than an error.

``LazyKernel`` wraps a plain Python function that is compiled on its first
call, so that merely importing a module that holds one costs nothing (numba
itself takes 0.2 to 0.4 s to import, and as much again to set up LLVM).

Numba keys its cache on the source file of the decorated function only:
compiler options belong at the decoration site, in the same file as the
kernel, so that changing them changes the file and invalidates the cache.
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections.abc import Callable
from typing import Any


def jit(fn: Callable[..., Any] | None = None, /, **options: Any) -> Any:
    """``numba.njit(cache=True, **options)``, without the cache if it cannot be written.

    ``jit(fn, **options)`` compiles ``fn``; ``@jit(**options)`` decorates.
    """
    if fn is None:
        return functools.partial(jit, **options)
    import numba

    if options.get("inline") == "always":
        # Only ever compiled into its callers (whose cache entries hold it): a
        # cache of its own would never be read, and setting one up costs about
        # 1 ms per function in every process.
        return numba.njit(**options)(fn)
    try:
        dispatcher = numba.njit(cache=True, **options)(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(**options)(fn)
    if hasattr(getattr(dispatcher, "_cache", None), "load_overload"):
        dispatcher._cache = _TolerantCache(dispatcher._cache)
    return dispatcher


class _TolerantCache:
    """numba's per-function cache, where an entry that cannot be read or written is a miss.

    A truncated or garbled index (an interrupted copy, a half-restored CI cache)
    would otherwise make every call raise an unpickling error: it is reset
    instead, and the kernel compiled again.
    """

    def __init__(self, cache: Any) -> None:
        self._inner = cache

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        try:
            return self._inner.load_overload(sig, target_context)
        except Exception:
            with contextlib.suppress(Exception):
                self._inner.flush()  # an empty index in its place
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        with contextlib.suppress(Exception):  # runs uncached, as without a cache folder
            self._inner.save_overload(sig, data)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


class LazyKernel:
    """A Python function compiled with ``jit(fn, **options)`` on its first call.

    ``py_func`` stays callable as plain Python (slow, same results): it is the
    reference the tests compare the compiled kernel against.
    """

    def __init__(self, fn: Callable[..., Any], **options: Any) -> None:
        self.py_func = fn
        self.options = options
        self._lock = threading.Lock()
        self._dispatcher: Any = None
        functools.update_wrapper(self, fn)

    @property
    def dispatcher(self) -> Any:
        """The numba dispatcher (compiled, or loaded from the cache, per signature on use)."""
        if self._dispatcher is None:
            with self._lock:
                if self._dispatcher is None:
                    self._dispatcher = jit(self.py_func, **self.options)
        return self._dispatcher

    def __call__(self, *args: Any) -> Any:
        return self.dispatcher(*args)
