"""The built-in layer kinds, in preset and scene order (each module registers itself)."""

from importlib import import_module

from . import BUILTIN

for _name in BUILTIN:
    import_module(f"{__package__}.{_name}")
