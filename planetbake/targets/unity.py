"""unity: UnityGLTF / glTFast for glTF, Unity's USD importer for USD."""

from . import Target, register

register(
    Target(
        name="unity",
        summary="Unity: MSFT_lod plus <name>_LOD<n> nodes, instanceable USD references",
        engine="Unity (UnityGLTF, glTFast, the USD importer)",
        formats=("glb", "usdc"),
        gltf_lods="msft_lod+names",
        lod_files=False,
        usd_instancing="instanceable",
        colors="unorm16",
    )
)
