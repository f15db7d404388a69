"""godot: Godot 4's glTF importer (no USD import, no compression or quantisation)."""

from . import Target, register

register(
    Target(
        name="godot",
        summary="Godot 4: one glb, _LOD<n> nodes, plain-node instances, -colonly colliders, "
        "nothing required",
        engine="Godot 4",
        formats=("glb",),
        gltf_lods="nodes",
        lod_files=False,
        instancing="nodes",
        colors="unorm16",
        colliders="godot",
        allowed_formats=("glb", "gltf"),
        refuses=frozenset(
            {"KHR_mesh_quantization", "EXT_meshopt_compression", "KHR_draco_mesh_compression"}
        ),
    )
)
