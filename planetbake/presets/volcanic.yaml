# A young volcanic world: black basalt, glowing lava lowlands, ash-grey peaks.
description: Black basalt ridges over glowing lava seas
seed: 666
planet:
  lods: [6, 5, 4, 3]
terrain:
  max_deformation: 0.14
  scale: 1.4
  offset: -0.2
  sea_level: -0.25
  layers:
    - {kind: ridged, weight: 0.6, frequency: 1.8, octaves: 6, gain: 3.0}
    - {kind: hetero, weight: 0.4, frequency: 1.0, octaves: 6, offset: 1.2}
palette:
  blend: 0.25
  range: [-1, 1]
  bands:                # lava below the sea level -0.25 (the lowest 3 of 8 weights)
    - {color: "#ff6a00", weight: 1.5}
    - {color: "#b02800", weight: 1.5}
    - {color: "#9a2c0a", weight: 0.35}   # a glowing crust along the lava's shores
    - {color: "#3e1a10", weight: 0.5}    # cooling crust
    - {color: "#1e1818", weight: 1.6}    # basalt
    - {color: "#3d3634", weight: 1.5}
    - {color: "#7d756e", weight: 0.8}    # ash on the high ridges
    - {color: "#aaa29a", weight: 0.25}
ocean:
  level: 5
materials:
  ash: {base: cloud, diffuse: "#5a5450", opacity: 0.9}
  basalt: {base: rock, diffuse: "#ffffff", specular: "#202020", shininess: 30}
  lava:                 # an instance of the built-in ocean: only these keys differ
    base: ocean
    diffuse: "#ff4500"
    emissive: "#ff5a10"
    emissive_strength: 4.0
    specular: "#ffaa60"
    shininess: 20
    opacity: 0.9
assign:
  terrain: basalt
  ocean: lava
vegetation:             # only the dead survive
  - {kind: dead, height: [0.1, 0.6], size: 0.03, spacing: 0.12, density: 0.5, material: bark}
rocks:                  # basalt blocks, dark and gathered in fields (they were white specks)
  {size: 0.008, spacing: 0.035, max_slope: 75, height: [0.0, 2.0], material: basalt,
   color: "#3e3632", clusters: 6}
clouds:                 # ash clouds
  coverage: 0.55
  material: ash
ring: {enabled: false}
