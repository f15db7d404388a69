"""KHR_node_visibility: a node (and everything below it) not drawn.

The ``nodes`` LOD layout (Godot) puts every level in the scene; the coarser
ones carry ``{"visible": false}`` so that a client reading the extension
(Godot 4.5+, UnityGLTF, Babylon.js) shows LOD0 alone until an import script
assigns visibility ranges. It is never required: a client without it draws
every level, as it would without the extension.
"""

from __future__ import annotations

from ..spec import P

NAME = "KHR_node_visibility"
SCHEMA = {"visible": P("bool")}


def write(node: dict, visible: bool) -> None:
    """Record ``visible`` on ``node`` in place (nothing when it is visible: the default)."""
    if not visible:
        node.setdefault("extensions", {})[NAME] = {"visible": False}


def visible(node: dict) -> bool:
    """Whether a (validated) node is drawn by a client reading the extension."""
    ext = (node.get("extensions") or {}).get(NAME)
    return not isinstance(ext, dict) or ext.get("visible", True) is not False
