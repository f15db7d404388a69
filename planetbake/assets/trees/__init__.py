"""Tree species, all on the one branching model (``assets.branching``).

``TREE_KINDS[name](params, rng) -> TriMesh``: adding a species is one
module (params, ``skeleton``, ``mesh``) and one entry below.
"""

from __future__ import annotations

from . import broadleaf, bush, cactus, conifer, dead, palm
from ._base import Blobs, TreeKind, TreeSkeleton

TREE_KINDS: dict[str, TreeKind] = {
    "conifer": TreeKind("conifer", conifer.ConiferParams, conifer.skeleton, conifer.mesh),
    "broadleaf": TreeKind(
        "broadleaf", broadleaf.BroadleafParams, broadleaf.skeleton, broadleaf.mesh
    ),
    "palm": TreeKind("palm", palm.PalmParams, palm.skeleton, palm.mesh),
    "bush": TreeKind("bush", bush.BushParams, bush.skeleton, bush.mesh),
    "cactus": TreeKind("cactus", cactus.CactusParams, cactus.skeleton, cactus.mesh),
    "dead": TreeKind("dead", dead.DeadParams, dead.skeleton, dead.mesh),
}

__all__ = ["TREE_KINDS", "Blobs", "TreeKind", "TreeSkeleton"]
