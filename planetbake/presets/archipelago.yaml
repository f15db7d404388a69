# A water world: turquoise shallows and a scatter of small green islands.
description: A turquoise water world dotted with small islands
seed: 99
planet:
  lods: [7, 6, 5, 4]
terrain:
  max_deformation: 0.06
  scale: 1.4
  offset: -0.15
  sea_level: 0.0
  layers:
    - {kind: fbm, weight: 0.7, frequency: 3.0, octaves: 6, persistence: 0.5}
    - {kind: hetero, weight: 0.3, frequency: 5.0, octaves: 4}
palette:
  blend: 0.35
  per_face: false
  range: [-0.6, 0.3]    # sea level 0 at two thirds of the table
  bands:                # below the sea: weights 6; above it: 3
    - {color: "#0a3d62", weight: 2.5}
    - {color: "#1f8fa8", weight: 2.5}
    - {color: "#5fd0c8", weight: 1}
    - {color: "#f0e2b0", weight: 0.6}
    - {color: "#4caf50", weight: 1.6}
    - {color: "#2e7d32", weight: 0.8}
ocean:
  level: 5
materials:
  ocean: {diffuse: "#25a5c8", specular: "#d0d0d0", shininess: 200, opacity: 0.55}
climate: {}             # biomes from temperature and moisture: icy islands near the poles
vegetation:             # beaches and green island tops
  - {kind: palm, height: [0.0, 0.12], size: 0.03, spacing: 0.04}
  - {kind: broadleaf, height: [0.08, 1.0], size: 0.028, spacing: 0.04}
  - {kind: bush, height: [0.02, 1.0], size: 0.014, spacing: 0.05}
rocks: {size: 0.006, spacing: 0.08, height: [0.0, 2.0], count: 120}
clouds: {coverage: 0.6, spacing: 0.25}
ring: {enabled: false}
