"""The command line: parse, call the library, turn typed errors into exit codes.

Exit codes: 0 ok, 1 internal error, 2 bad input (preset, flags, output path,
a size the machine cannot hold). A traceback is shown only with --debug.
"""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from typing import Any

import click

from . import __version__

debug_option = click.option("--debug", is_flag=True, help="Show tracebacks of internal errors.")
quiet_option = click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")
json_option = click.option(
    "--json", "as_json", is_flag=True, help="Print a machine-readable summary on stdout."
)


def handle_errors(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Map planetbake's typed errors to one line on stderr and the exit status."""

    @functools.wraps(fn)
    def wrapper(*args: Any, debug: bool = False, **kwargs: Any) -> Any:
        from .errors import PlanetbakeError

        try:
            return fn(*args, **kwargs)
        except PlanetbakeError as exc:
            if debug:
                raise
            click.echo(f"planetbake: error: {exc}", err=True)
            sys.exit(exc.exit_code)
        except KeyboardInterrupt:
            click.echo("planetbake: interrupted; nothing was written", err=True)
            sys.exit(130)
        except Exception as exc:  # an internal error: short message, code 1
            if debug:
                raise
            click.echo(
                f"planetbake: internal error: {type(exc).__name__}: {exc} (rerun with --debug)",
                err=True,
            )
            sys.exit(1)

    return wrapper


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="planetbake")
def main() -> None:
    """Bake stylized procedural planets into game-ready glTF.

    Exit status: 0 ok, 1 internal error, 2 bad input.
    """


@main.command()
@click.argument("preset_file", required=False, type=click.Path(dir_okay=False))
@click.option("--preset", "preset_name", metavar="NAME", help="Bake a built-in preset.")
@click.option("-o", "--out", default="out", show_default=True, help="Output root folder.")
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), help="Override the preset's seed.")
@click.option("--lod", type=click.IntRange(0, 14), help="Most detailed subdivision level.")
@click.option(
    "--allow-external-textures", is_flag=True,
    help="Accept texture paths outside the preset file's folder.",
)  # fmt: skip
@click.option(
    "--format", "formats", multiple=True, type=click.Choice(["glb", "gltf", "usdc", "usda", "usdz"]),
    help="Output format (repeatable); default from the preset.",
)  # fmt: skip
@quiet_option
@json_option
@debug_option
@handle_errors
def build(
    preset_file, preset_name, out, seed, lod, allow_external_textures, formats, quiet, as_json
) -> None:
    """Bake PRESET_FILE (or --preset NAME, or the embedded default) into OUT/<name>/."""
    from .commands import bake_command

    report = bake_command(
        preset_file, preset_name, out, seed=seed, lod=lod, formats=formats,
        allow_external_textures=allow_external_textures,
        progress=None if quiet or as_json else _progress,
    )  # fmt: skip
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        click.echo(f"wrote {report['folder']}/")
        for f in report["files"]:
            click.echo(f"  {f['path']:<24} {f['bytes']:>12,} bytes")


def _progress(stage: str, seconds: float) -> None:
    click.echo(f"  {stage:<10} {seconds:8.3f} s", err=True)


@main.command()
@json_option
@debug_option
@handle_errors
def presets(as_json: bool) -> None:
    """List the built-in presets."""
    from .commands import list_presets

    rows = list_presets()
    if as_json:
        click.echo(json.dumps(rows, indent=2))
        return
    for row in rows:
        click.echo(f"{row['name']:<14} {row['description']}")


@main.command()
@debug_option
@handle_errors
def schema() -> None:
    """Print the JSON Schema of the preset format (for editor completion)."""
    from .preset.model import Preset

    click.echo(json.dumps(Preset.model_json_schema(), indent=2))


if __name__ == "__main__":
    main()
