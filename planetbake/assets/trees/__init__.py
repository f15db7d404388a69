"""Tree species, all on the one branching model (``assets.branching``).

``SPECIES[name](params, rng) -> TriMesh``. A species is one module (frozen
params, ``skeleton``, ``mesh``) that ends with ``register(Species(...))``,
and one name in ``BUILTIN`` below (the order of ``SPECIES``). The preset's
vegetation ``kind``, ``planetbake schema`` and the README's list read
``SPECIES``.
"""

from __future__ import annotations

from importlib import import_module

from ._base import SPECIES, Blobs, Species, TreeSkeleton, register

BUILTIN = ("conifer", "broadleaf", "palm", "bush", "cactus", "dead")

for _name in BUILTIN:
    import_module(f"{__package__}.{_name}")

__all__ = ["SPECIES", "Blobs", "Species", "TreeSkeleton", "register"]
