"""Presets: YAML validated once, at the edge, into frozen typed configuration.

``Preset`` (pydantic, about 0.15 s to import with its models) is imported on
first use, so that listing the built-in presets does not pay for it.
"""

from __future__ import annotations

from typing import Any

from .loader import builtin_names, builtin_path, load_preset, load_preset_text, preset_description

__all__ = [
    "Preset",
    "builtin_names",
    "builtin_path",
    "load_preset",
    "load_preset_text",
    "preset_description",
]


def __getattr__(name: str) -> Any:
    if name == "Preset":
        from .model import Preset

        return Preset
    raise AttributeError(f"module 'planetbake.preset' has no attribute {name!r}")
