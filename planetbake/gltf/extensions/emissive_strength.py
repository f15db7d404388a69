"""KHR_materials_emissive_strength: emission above 1 as factor * strength.

The writer splits a Phong Ke into emissiveFactor = Ke / max(Ke) and
emissiveStrength = max(Ke) (materials.emissive_split); the reader multiplies back.
"""

from __future__ import annotations

from ..spec import P

NAME = "KHR_materials_emissive_strength"
SCHEMA = {"emissiveStrength": P("num", lo=0.0)}


def write(strength: float) -> dict | None:
    """The extension object for ``strength``; None when it is at most 1 (no extension)."""
    return {"emissiveStrength": strength} if strength > 1.0 else None


def read(material: dict) -> float:
    """The emissive strength of a (validated) material, 1 without the extension."""
    ext = (material.get("extensions") or {}).get(NAME) or {}
    return float(ext.get("emissiveStrength", 1.0))
