"""web: three.js and Babylon.js, smallest files (quantised, meshopt-compressed glb)."""

from . import Target, register

register(
    Target(
        name="web",
        summary="three.js / Babylon.js: quantised, EXT_meshopt_compression, one glb",
        engine="three.js (GLTFLoader + MeshoptDecoder) and Babylon.js",
        formats=("glb",),
        compression="meshopt",
        positions="int16",
        normals="snorm8",
        colors="unorm16",
        instance_transforms="quantized",
        allowed_formats=("glb", "gltf"),
    )
)
