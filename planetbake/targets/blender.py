"""blender: Blender's glTF and USD importers."""

from . import Target, register

register(
    Target(
        name="blender",
        summary="Blender: glb with GPU instances and planet_LOD<n> files, USD beside it",
        engine="Blender (glTF importer; EXT_meshopt_compression from 5.2, USD importer)",
        formats=("glb", "usdc"),
        colors="unorm16",
    )
)
