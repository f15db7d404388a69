"""generic: portable output that requires no extension (the default)."""

from . import Target, register

register(
    Target(
        name="generic",
        summary="portable: valid everywhere, nothing required; LODs through MSFT_lod and "
        "planet_LOD<n> files",
        engine="any glTF 2.0 or USD reader",
        formats=("glb", "usdc"),
    )
)
