"""A click choice over a registry's keys, so CLI choices derive from the registries.

The registry's module is imported when a value is checked (or completed), not
when the CLI is imported or its help is drawn: ``planetbake build --help`` stays
instant and shows the metavar (``FORMAT``); a bad value's error lists the keys.
"""

from __future__ import annotations

import sys
from importlib import import_module
from typing import Any

import click


class RegistryChoice(click.Choice):
    """``click.Choice`` whose choices are the keys of ``module.name`` (a dict)."""

    def __init__(
        self, module: str, name: str, metavar: str = "FORMAT", case_sensitive: bool = True
    ) -> None:
        self._where = (module, name)
        self._metavar = metavar
        self.case_sensitive = case_sensitive

    @property
    def choices(self) -> tuple[str, ...]:  # type: ignore[override]
        module, name = self._where
        return tuple(getattr(import_module(module), name))

    def get_metavar(self, param: Any, ctx: Any) -> str | None:
        if self._where[0] in sys.modules:  # already paid for: list the keys
            return super().get_metavar(param, ctx)
        return self._metavar
