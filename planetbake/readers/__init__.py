"""Old home of the glTF reader, kept for imports from before planetbake/gltf/."""
