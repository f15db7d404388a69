"""Presets: YAML validated once, at the edge, into frozen typed configuration."""

from .loader import builtin_names, builtin_path, load_preset, load_preset_text
from .model import Preset

__all__ = ["Preset", "builtin_names", "builtin_path", "load_preset", "load_preset_text"]
