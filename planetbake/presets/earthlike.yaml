# An Earth-like world: deep oceans, beaches, green lowlands, rocky highlands, snow caps.
description: Earth-like oceans, green continents and snowy peaks
seed: 7
planet:
  radius: 1.0
  lods: [6, 5, 4, 3]
terrain:
  max_deformation: 0.10
  scale: 2.0
  offset: -0.15
  sea_level: 0.0
  layers:
    - {kind: hetero, weight: 0.7, frequency: 1.1, octaves: 7}
    - {kind: ridged, weight: 0.3, frequency: 2.2, octaves: 5}
palette:
  blend: 0.2
  range: [-0.8, 0.8]    # sea level (height 0) sits in the middle of the table
  bands:                # below the sea: weights 2.5 + 2.5 = 5; above it: 5
    - {color: "#0b2350", weight: 2.5}
    - {color: "#1c5a9c", weight: 2.5}
    - {color: "#e6d59b", weight: 0.4}
    - {color: "#5a9e3c", weight: 1.6}
    - {color: "#2f6e2a", weight: 1.3}
    - {color: "#7b6b59", weight: 1.0}
    - {color: "#f5f5f5", weight: 0.7}
ocean:
  level: 5
materials:
  ocean: {diffuse: "#2a6fb5", specular: "#b0b0b0", shininess: 140, opacity: 0.65}
  lake: {diffuse: "#2c6fb0", opacity: 0.85}    # fresh water reads blue over its shallow bed
  river: {diffuse: "#3a86c8", opacity: 0.9}
climate:                # biomes from temperature and moisture (the built-in Whittaker-style table)
  wind: 2               # a rain shadow: moisture travels badly against the prevailing winds
  uphill: 0.3           # and over high ground
vegetation:             # each kind in its biomes, by altitude above the sea
  - {kind: palm, height: [0.0, 0.15], biomes: [rainforest, savanna], size: 0.035, spacing: 0.07}
  - {kind: broadleaf, height: [0.02, 0.5], biomes: [temperate_forest, rainforest], size: 0.035, spacing: 0.035}
  - {kind: conifer, height: [0.02, 0.8], biomes: [taiga], size: 0.04, spacing: 0.035}
  - {kind: bush, height: [0.02, 0.6], biomes: [grassland, savanna], size: 0.018, spacing: 0.07}
  - {kind: cactus, height: [0.02, 0.6], biomes: [desert], size: 0.022, spacing: 0.08}
erosion: {steps: 6}     # rivers cut valleys, slopes settle
rivers:                 # depressions filled; lakes where they hold water, rivers to the sea
  threshold: 0.0006
  width: 0.005
  max_width: 0.014
rocks:                  # small, in the mountains and the dry lands, coloured by biome
  size: 0.007
  spacing: 0.05
  height: [0.05, 2.0]
  biomes: [rock, tundra, taiga, desert, grassland, ice]
  clusters: 5
  by_biome:
    desert: {color: "#b87848", size: 0.009}
    ice: {color: "#c8d4de"}
    grassland: {size: 0.005}
clouds: {coverage: 0.5, radius: 1.2}
ring: {enabled: false}
