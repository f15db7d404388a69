"""A click choice over a registry's keys, so CLI choices derive from the registries.

The registry's module is imported on first use (parsing or help of the one
command that has the option), not when the CLI is imported: ``planetbake
--help`` stays instant.
"""

from __future__ import annotations

from importlib import import_module

import click


class RegistryChoice(click.Choice):
    """``click.Choice`` whose choices are the keys of ``module.name`` (a dict)."""

    def __init__(self, module: str, name: str, case_sensitive: bool = True) -> None:
        self._where = (module, name)
        self.case_sensitive = case_sensitive

    @property
    def choices(self) -> tuple[str, ...]:  # type: ignore[override]
        module, name = self._where
        return tuple(getattr(import_module(module), name))
