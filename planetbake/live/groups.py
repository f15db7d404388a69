"""What ``planetbake view`` shows and hides: toggle groups and their keys.

A group is a root node's role where the writer records one that is not an
instancer's (the planet, its albedo LOD, the ocean with the rivers and lakes:
all the water one toggle, colliders), else the root
node's name: an instancer is named by its layer key (``layers.BUILTIN``), and
files without roles are grouped by name too. The keys of the layer groups come
from the layer table, so a new built-in kind gets its toggle where it is declared.
"""

from __future__ import annotations

from ..layers import BUILTIN
from ..scene import Role

# Roles drawn as their own group; instancer roles (ground, airborne, ring) group by
# their layer key instead (two airborne kinds are two groups).
ROLE_GROUPS = {
    Role.PLANET: "planet",
    Role.ALBEDO: "planet",
    Role.OCEAN: "ocean",
    Role.RIVER: "ocean",  # the water shows and hides as one
    Role.LAKE: "ocean",
    Role.COLLIDER: "colliders",
}
GROUPS = ("planet", "ocean", *BUILTIN, "colliders")
# key -> the group it shows and hides
TOGGLES = {"o": "ocean", **{key: group for group, key in BUILTIN.items()}, "x": "colliders"}
