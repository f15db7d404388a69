"""The preview options are declared once (planetbake/preview_options.py) and the
CLI's click options are built from those fields: defaults, ranges and parsers
cannot drift between ``preview``, ``build --preview``, ``view`` and ``watch``."""

from __future__ import annotations

from dataclasses import fields

import click
import pytest

from planetbake.cli import main
from planetbake.errors import InputError
from planetbake.preview_options import (
    CLI_FIELDS,
    OPTION_RANGES,
    PreviewOptions,
    default_size,
    parse_background,
    parse_light,
)


def _params() -> dict[str, click.Parameter]:
    return {p.name: p for p in main.commands["preview"].params if p.name}


def test_every_cli_field_is_an_option_with_the_fields_default_and_range():
    params = _params()
    for f in CLI_FIELDS:
        p = params[f.name]
        if f.metadata["parse"]:
            # Typed as text: the option's default text parses to the field's default.
            text = p.default
            assert (f.metadata["parse"](text) if text else None) == f.default, f.name
            continue
        assert p.default == f.default, f.name
        lo, hi = f.metadata["range"]
        assert (p.type.min, p.type.max) == (lo, hi), f.name
        assert bool(getattr(p.type, "min_open", False)) == f.metadata["min_open"], f.name


def test_size_default_is_the_width_and_height_fields():
    assert _params()["size"].default == default_size() == "512"
    assert (PreviewOptions().width, PreviewOptions().height) == (512, 512)


def test_ranges_come_from_the_fields():
    ranged = [f.name for f in fields(PreviewOptions) if f.metadata["range"]]
    assert [name for name, _, _ in OPTION_RANGES] == ranged
    open_low = {f.name for f in fields(PreviewOptions) if f.metadata["min_open"]}
    for name, lo, hi in OPTION_RANGES:
        PreviewOptions(**{name: hi})  # the bounds themselves are allowed
        if name not in open_low:
            PreviewOptions(**{name: lo})
        for bad in (hi + 1, lo - 1) if name not in open_low else (hi + 1, lo):
            with pytest.raises(InputError, match=f"--{name}: "):
                PreviewOptions(**{name: bad})


def test_from_cli_parses_text_and_keeps_defaults_for_none():
    opts = PreviewOptions.from_cli(light="1,0,0", background="transparent", yaw=None, fov=40.0)
    assert opts.light == (1.0, 0.0, 0.0)
    assert opts.background == (0.0, 0.0, 0.0, 0.0)
    assert opts.yaw == PreviewOptions().yaw and opts.fov == 40.0
    with pytest.raises(TypeError, match="not preview options"):
        PreviewOptions.from_cli(colour="red")


@pytest.mark.parametrize("text", ["1,2", "a,b,c", "0,0,0", "nan,0,1"])
def test_parse_light_refuses(text):
    with pytest.raises(InputError, match="--light: "):
        parse_light(text)


def test_parse_background_keeps_the_cli_spelling():
    assert parse_background(" FFF ") == (1.0, 1.0, 1.0, 1.0)
    assert parse_background("TRANSPARENT") == (0.0, 0.0, 0.0, 0.0)
    with pytest.raises(InputError, match="--background: 'red' is not #rrggbb"):
        parse_background("red")
