# A dry world: dunes, mesas and salt flats, no ocean.
description: Dry dunes, red mesas and salt flats, no ocean
seed: 42
planet:
  lods: [6, 5, 4, 3]
terrain:
  max_deformation: 0.09
  scale: 1.3
  offset: 0.1
  sea_level: -0.8       # no ocean: plants may stand almost anywhere
  layers:               # mesas: flat-topped terraces with steep sides, over dunes
    - {kind: terraced, weight: 0.65, frequency: 1.6, octaves: 4, persistence: 0.45, steps: 5}
    - {kind: fbm, weight: 0.2, frequency: 2.5, octaves: 5, persistence: 0.45}
    - {kind: ridged, weight: 0.15, frequency: 1.2, octaves: 4, gain: 2.5}
palette:
  range: [-1, 1]
  blend: 0.0
  per_face: true
  bands:
    - {color: "#d8cfc0", weight: 1}
    - {color: "#e3b778", weight: 3}
    - {color: "#d39a55", weight: 2}
    - {color: "#b5653a", weight: 1.5}
    - {color: "#7f3b24", weight: 1}
ocean:
  enabled: false
materials:
  terrain: {specular: "#0a0a0a", shininess: 4}
vegetation:             # dry-land plants only
  - {kind: cactus, height: [0.1, 0.9], max_slope: 20, size: 0.03, spacing: 0.08}
  - {kind: dead, height: [0.3, 1.2], size: 0.03, spacing: 0.12, density: 0.6, material: bark}
  - {kind: bush, height: [0.05, 0.8], size: 0.014, spacing: 0.09, moisture: [0.0, 1.0]}
rocks:                  # sandstone boulders, gathered in patches under the mesas
  {size: 0.007, spacing: 0.035, max_slope: 70, color: "#a0603a", clusters: 4}
clouds: {coverage: 0.08, spacing: 0.4}
ring: {enabled: false}
