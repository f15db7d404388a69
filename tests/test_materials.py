"""Phong parameters to glTF metallic-roughness (the mapping in ../shared/INTEROP.md)."""

from __future__ import annotations

import pytest

from planetbake.materials import Material, emissive_split, roughness, specular_color_factor
from planetbake.writers.gltf import material_json


@pytest.mark.parametrize(("n", "expected"), [(10, 0.64), (100, 0.37), (1000, 0.21), (0, 1.0)])
def test_roughness_from_specular_power(n: float, expected: float) -> None:
    assert roughness(n) == pytest.approx(expected, abs=0.005)


def test_specular_colour_becomes_f0_factor() -> None:
    assert specular_color_factor((0.04, 0.02, 0.0)) == pytest.approx([1.0, 0.5, 0.0])


def test_emissive_above_one_splits_into_strength() -> None:
    factor, strength = emissive_split((4.0, 2.0, 0.0))
    assert factor == [1.0, 0.5, 0.0] and strength == 4.0
    assert emissive_split((0.5, 0.2, 0.0)) == ([0.5, 0.2, 0.0], 1.0)


def test_material_json() -> None:
    m = Material(
        "lava",
        diffuse=(1, 0.2, 0),
        specular=(0.04, 0.04, 0.04),
        shininess=100,
        emissive=(3.0, 1.5, 0.0),
        opacity=0.5,
        ambient=(0.1, 0.1, 0.1),
    )
    doc, used = material_json(m)
    pbr = doc["pbrMetallicRoughness"]
    assert pbr["baseColorFactor"] == [1, 0.2, 0, 0.5]
    assert pbr["metallicFactor"] == 0.0
    assert pbr["roughnessFactor"] == pytest.approx(0.37, abs=0.005)
    assert doc["alphaMode"] == "BLEND"
    assert doc["emissiveFactor"] == [1.0, 0.5, 0.0]
    assert doc["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] == 3.0
    assert "KHR_materials_specular" not in doc.get("extensions", {})  # Ks = 0.04: the default
    assert used == ["KHR_materials_emissive_strength"]
    assert doc["extras"]["phong"]["ambient"] == [0.1, 0.1, 0.1]  # no glTF equivalent: kept
