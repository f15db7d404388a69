"""Phong-style materials and their mapping to glTF's metallic-roughness.

The mapping follows ../shared/INTEROP.md:
baseColor = diffuse (linear), metallic = 0,
roughness = (2 / (n + 2)) ** 0.25 for specular power n,
KHR_materials_specular specularColorFactor = Ks / 0.04,
emissive above 1 split into emissiveFactor and KHR_materials_emissive_strength.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .preset.colors import srgb_to_linear
from .preset.model import PhongMaterial

F0_DIELECTRIC = 0.04


@dataclass(frozen=True)
class Material:
    """A flattened Phong material, colours linear RGB.

    vertex_colors: the mesh's COLOR_0 multiplies the diffuse colour.
    base: the name of the material this one is an instance of (None for a base
    material); overrides: the Phong fields the instance sets itself, the rest
    coming from its base. The values here are always the flattened, effective ones.
    """

    name: str
    diffuse: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ambient: tuple[float, float, float] = (0.0, 0.0, 0.0)
    specular: tuple[float, float, float] = (0.1, 0.1, 0.1)
    shininess: float = 16.0
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)
    opacity: float = 1.0
    vertex_colors: bool = False
    base: str | None = None
    overrides: tuple[str, ...] = ()

    @property
    def blended(self) -> bool:
        return self.opacity < 1.0


def from_preset(name: str, m: PhongMaterial, *, vertex_colors: bool = False) -> Material:
    """A Material from a preset's sRGB-authored PhongMaterial."""

    def lin(c: tuple[float, float, float]) -> tuple[float, float, float]:
        return tuple(float(x) for x in srgb_to_linear(c))  # type: ignore[return-value]

    emissive = tuple(x * m.emissive_strength for x in lin(m.emissive))
    return Material(
        name=name,
        diffuse=lin(m.diffuse),
        ambient=lin(m.ambient),
        specular=lin(m.specular),
        shininess=float(m.shininess),
        emissive=emissive,  # type: ignore[arg-type]
        opacity=float(m.opacity),
        vertex_colors=vertex_colors,
    )


def roughness(shininess: float) -> float:
    """glTF roughness for Phong specular power n: (2 / (n + 2)) ** 0.25."""
    return float((2.0 / (shininess + 2.0)) ** 0.25)


def specular_color_factor(specular: tuple[float, float, float]) -> list[float]:
    """KHR_materials_specular specularColorFactor: Ks / 0.04 (f0 = 0.04 * factor)."""
    return [float(c) / F0_DIELECTRIC for c in specular]


def emissive_split(emissive: tuple[float, float, float]) -> tuple[list[float], float]:
    """(emissiveFactor in [0, 1], strength >= 1) with factor * strength = emissive."""
    peak = float(np.max(emissive))
    if peak <= 1.0:
        return [float(c) for c in emissive], 1.0
    return [float(c) / peak for c in emissive], peak
