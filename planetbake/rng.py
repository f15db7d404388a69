"""Seed derivation: every generator gets its own stream from (seed, names).

Streams are keyed by name so that changing one asset never reshuffles another.
The derivation uses BLAKE2b on the text of the key, so it is the same on every
machine, Python and numpy version. The permutation for the noise is built
from that key by a Fisher-Yates shuffle driven by SplitMix64 in plain integer
arithmetic, so noise does not depend on numpy's (unversioned) sampling
algorithms either.
"""

from __future__ import annotations

import hashlib

import numpy as np

_MASK64 = (1 << 64) - 1


def derive_seed(seed: int, *names: str | int) -> int:
    """A 64-bit seed for the stream named ``names`` under the preset ``seed``."""
    key = "/".join([str(int(seed)), *(str(n) for n in names)]).encode()
    return int.from_bytes(hashlib.blake2b(key, digest_size=8).digest(), "little")


def generator(seed: int, *names: str | int) -> np.random.Generator:
    """A numpy Generator (PCG64) for the stream named ``names``."""
    return np.random.Generator(np.random.PCG64(derive_seed(seed, *names)))


def _splitmix64(state: int) -> tuple[int, int]:
    state = (state + 0x9E3779B97F4A7C15) & _MASK64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
    return state, z ^ (z >> 31)


def permutation(seed: int, *names: str | int, size: int = 256) -> np.ndarray:
    """A seeded permutation of ``range(size)``, shape (size,), int32.

    A Python loop over ``size`` (256) entries, not over vertices.
    """
    state = derive_seed(seed, *names)
    perm = list(range(size))
    for i in range(size - 1, 0, -1):
        state, r = _splitmix64(state)
        j = r % (i + 1)
        perm[i], perm[j] = perm[j], perm[i]
    return np.asarray(perm, dtype=np.int32)
