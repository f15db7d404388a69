# A custom preset: every key is optional; `planetbake schema` documents them all.
#   planetbake build examples/custom.yaml -o out
name: custom
description: A mossy world with two noise layers and blended bands
seed: 2026
planet:
  radius: 1.0            # scene units at height 0
  lods: [6, 5, 4, 3]     # LOD0 (most detailed) first
  shading: flat          # flat: one normal per face (low-poly); smooth: shared vertices
terrain:
  max_deformation: 0.1   # largest displacement, in planet radii
  scale: 2.0             # multiplies the noise sum
  offset: -0.1           # added after scaling
  sea_level: 0.0         # -1 deepest .. 1 highest
  layers:
    - {kind: hetero, weight: 0.6, frequency: 1.3, octaves: 7}   # smooth lowlands, jagged peaks
    - {kind: ridged, weight: 0.4, frequency: 2.4, octaves: 5, gain: 2.0}
palette:
  range: [-0.8, 0.8]     # heights at the bottom and top of the table
  blend: 0.3             # 0: hard band edges
  per_face: true         # one colour per triangle
  bands:                 # lowest first; weight = share of the range
    - {color: "#123456", weight: 5}
    - {color: "#d9c98f", weight: 0.4}
    - {color: "#6b8e23", weight: 2.6}
    - {color: "#556b2f", weight: 1.2}
    - {color: "#eeeeee", weight: 0.8}
ocean:
  enabled: true
  level: 5
  shading: smooth
materials:
  terrain: {specular: "#1a1a1a", shininess: 12}
  ocean: {diffuse: "#2b65a8", specular: "#c0c0c0", shininess: 160, opacity: 0.6}
output:
  formats: [glb]         # glb and/or gltf (.gltf + .bin)
  lod_files: true        # planet_LOD0.glb, planet_LOD1.glb, ...
