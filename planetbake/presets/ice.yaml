# A frozen world: pale glaciers, blue crevasses, a dark icy sea.
description: Glaciers and blue crevasses over a dark frozen sea
seed: 1234
planet:
  lods: [6, 5, 4, 3]
terrain:
  max_deformation: 0.08
  scale: 1.5
  offset: 0.0
  sea_level: -0.35
  layers:
    - {kind: ridged, weight: 0.8, frequency: 1.6, octaves: 6, offset: 1.0, gain: 2.0}
    - {kind: fbm, weight: 0.2, frequency: 4.0, octaves: 3}
palette:
  range: [-1, 1]
  blend: 0.5
  bands:
    - {color: "#0e1f33", weight: 2}
    - {color: "#3c6e8f", weight: 1}
    - {color: "#9cc9e0", weight: 2}
    - {color: "#dcefff", weight: 3}
    - {color: "#ffffff", weight: 2}
ocean:
  level: 4
  shading: flat
materials:
  ring: {diffuse: "#dce9f5"}   # tints the generated ring rocks
  terrain: {specular: "#606a70", shininess: 60}
  ocean: {diffuse: "#1a3550", specular: "#ffffff", shininess: 300, opacity: 0.8}
vegetation:             # a little taiga near the equator, nothing tropical
  - {kind: conifer, height: [0.05, 0.5], latitude: [0, 35], size: 0.035, spacing: 0.06}
  - {kind: dead, height: [0.1, 0.8], latitude: [0, 50], size: 0.03, spacing: 0.15, material: bark}
rocks:                  # dark moraine boulders in patches on the ice (they were even polka dots)
  {size: 0.008, spacing: 0.035, height: [0.0, 2.0], color: "#55606c", clusters: 5}
clouds: {coverage: 0.35}
ring:                   # an icy ring with the Cassini-like gap
  enabled: true
  edges: [1.45, 1.7, 1.78, 2.15]
  density: [1.0, 0.0, 0.6]
  count: 4000
  tilt: 28
