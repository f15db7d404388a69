# A catalogue: `planetbake catalogue examples/catalogue.yaml -o out/catalogue`
# Every key is checked like a preset's (file, line and key in the error; exit 2,
# nothing started). Jobs = presets x sweep combinations x seeds, then the rows.
name: example

# Built-in names (`planetbake presets`), `default`, or preset files relative to
# this file (e.g. custom.yaml beside it).
presets: [earthlike, desert, custom.yaml]

# A list ([1, 2, 3]) or a range: seeds 1..4.
seeds: {start: 1, count: 4}

# Dotted preset keys (list entries by index: terrain.layers.0.weight) and the
# values each takes; every combination is a job.
sweep:
  terrain.max_deformation: [0.06, 0.12]

# Shared by every job (the CLI's --lod and --format override these).
lod: 5
formats: [glb, usdc]

# Explicit jobs besides the product: a preset, a seed and keys to set.
rows:
  - {preset: ice, seed: 7, set: {terrain.sea_level: 0.1, ring.enabled: false}}
  - {preset: volcanic, seed: 3}
