# A custom preset showing every key of the format, each with a comment. Every key is
# optional (leave one out for its default); `planetbake schema` prints them all with
# their ranges. Lengths are in planet radii unless a comment says otherwise; colours
# are sRGB ("#rrggbb", "#rgb" or [r, g, b] in 0..1).
#   planetbake build examples/custom.yaml -o out
name: custom             # output folder name: lower case, digits, '-' and '_'
description: A mossy world with two noise layers and a thin ring   # free text, up to 500 characters
seed: 2026               # every random stream derives from it and its own name
planet:                  # the body and its level-of-detail chain
  radius: 1.0            # scene units at height 0 (0.001 to 1e6)
  lods: [5, 4, 3]        # subdivision level per LOD, LOD0 (most detailed) first
  shading: flat          # flat: one normal per face (low-poly); smooth: shared vertices
terrain:                 # displacement of the icosphere along its radius
  max_deformation: 0.1   # largest displacement, in planet radii
  scale: 2.0             # multiplies the noise sum
  offset: -0.1           # added after scaling
  sea_level: 0.0         # -1 deepest .. 1 highest
  layers:                # noise layers (or height maps), summed with their weights
    - kind: hetero       # fbm (plain sum), hetero (smooth lowlands, jagged peaks), ridged or terraced
      weight: 0.6        # weight of this layer in the sum
      octaves: 7         # noise evaluations summed
      frequency: 1.3     # noise cells per planet radius
      lacunarity: 2.0    # frequency ratio between octaves
      persistence: 0.5   # amplitude ratio between octaves
      offset: 1.0        # hetero: detail starts at height offset - 1; ridged: ridge offset
      gain: 2.0          # ridged: feedback of one octave on the next
    - {kind: ridged, weight: 0.4, frequency: 2.4, octaves: 5, gain: 2.0}  # sharp ridges
    - {kind: terraced, weight: 0.1, frequency: 2.0, octaves: 4, steps: 6}  # mesas: steps flat treads, steep risers
    - {kind: map, path: height.png, weight: 0.2, range: [-1, 1]}  # a bake's maps/height.png beside this file; range: heights of its 0 and 65535
palette:                 # colour table indexed by altitude
  range: [-0.8, 0.8]     # heights at the bottom and top of the table
  blend: 0.3             # 0: hard band edges .. 1: fully blended
  per_face: true         # one colour per triangle
  bands:                 # lowest first
    - color: "#123456"   # sRGB colour of the band
      weight: 5          # share of the altitude range
    - {color: "#d9c98f", weight: 0.4}   # beach
    - {color: "#6b8e23", weight: 2.6}   # moss
    - {color: "#556b2f", weight: 1.2}   # darker moss
    - {color: "#eeeeee", weight: 0.8}   # snow
ocean:                   # a translucent sphere at sea level
  enabled: true          # false: no ocean
  level: 5               # its subdivision level
  shading: smooth        # flat or smooth
materials:               # by name; built-ins: terrain, ocean, foliage, bark, rock, cloud, ring
  terrain: {specular: "#1a1a1a", shininess: 12}   # changes only the keys given
  ocean: {diffuse: "#2b65a8", specular: "#c0c0c0", shininess: 160, opacity: 0.6}  # bluer
  mossy:                 # a material instance: every key not set comes from its base
    base: terrain        # make this an instance of that material
    diffuse: "#f0f8e8"   # diffuse colour (times the vertex colours)
    ambient: "#000000"   # ambient colour (kept in extras)
    specular: "#202020"  # specular colour
    shininess: 10        # Phong specular power
    emissive: "#000000"  # emissive colour
    emissive_strength: 1.0  # multiplies emissive
    opacity: 1.0         # 1 opaque; below 1 alpha-blended
    texture: moss.png    # PNG or JPEG relative to this file (multiplies diffuse; UVs follow)
assign:                  # which material each generated mesh uses
  terrain: mossy         # the planet: the textured instance above
  ocean: ocean           # the sea sphere
erosion:                 # rivers' and slopes' wear on the finest LOD (leave out: none)
  enabled: true          # false: keep the section, bake without it
  steps: 6               # stream-power steps, each after a fresh flood (at most 64)
  strength: 0.04         # K dt per step: how deep the drainage cuts
  area_exponent: 0.5     # m of dh/dt = -K A^m S
  talus: 35              # thermal erosion's talus angle, degrees
  thermal_rate: 0.5      # share of half the steepest excess moved per sweep
  sweeps: 4              # thermal erosion sweeps (at most 64)
rivers:                  # lakes in the depressions, rivers where enough drains (leave out: none)
  enabled: true          # false: keep the section, bake without it
  threshold: 0.0005      # share of the surface (times the climate's moisture) a river drains
  width: 0.003           # a river's width at the threshold, planet radii
  max_width: 0.012       # the widest river, planet radii
  lift: 0.0005           # how far ribbons stand above the ground, planet radii
  carve: 0.0             # depth rivers cut into the finest LOD at the threshold (0: none)
  lakes: true            # false: every depression is filled instead
  min_lake: 0.001        # smaller depressions (share of the surface) are filled
  material: river        # the rivers' material (built in: an instance of ocean)
  lake_material: lake    # the lakes' material (built in: an instance of ocean)
climate:                 # temperature, moisture and biomes (leave out: colours by altitude alone)
  enabled: true          # false: keep the section, bake without it
  equator: 26            # sea-level temperature at the equator, degrees C
  pole: -24              # sea-level temperature at the poles, degrees C
  lapse: 40              # degrees lost per height unit above the sea
  temperature_noise: 12  # degrees per unit of the temperature noise (an fBm mostly within +-0.25)
  reach: 0.06            # planet radii over which the ocean's moisture falls to 1/e
  moisture_noise: 0.5    # share of moisture from a noise; the rest is nearness to the ocean
  wind: 2                # rain shadow: extra cost of carrying moisture against the wind (0: off)
  uphill: 0.3            # rain shadow: extra cost per height unit climbed
  rock_slope: 40         # faces steeper than this, in degrees, read as rock
  rock:                  # rock's colour bands by altitude, from the sea up
    - {color: "#6f675c", weight: 1}  # low rock
    - {color: "#9a948c", weight: 1}  # high rock
  fade: [6, 0.12]        # degrees and moisture a biome border fades over at palette.blend 1
  biomes:                # the table: the first row holding a climate wins, the last takes the rest
    - name: frost        # lower case, digits and '_' (not rock or ocean)
      temperature: [-100, -8]  # degrees C, [low, high); -100 and 100 are open ends
      moisture: [0, 1]   # 0 dry .. 1 wet, [low, high)
      bands:             # colour bands by altitude, from the sea to the top of palette.range
        - color: "#dfe9ef"  # the band's colour
          weight: 1      # its share of the altitude range
    - {name: moss, temperature: [-8, 100], moisture: [0.3, 1], bands: [{color: "#4f7a3a", weight: 2}, {color: "#7b6b59", weight: 1}]}  # wet lowlands
    - {name: heath, bands: [{color: "#8d8a55", weight: 2}, {color: "#a59f86", weight: 1}]}  # the rest: dry ground
albedo:                  # bake one LOD's colours into a UV-mapped texture (xatlas)
  enabled: false         # off here: it adds planet_albedo.* files
  lod: 1                 # which LOD of planet.lods (0 = most detailed)
  size: 512              # texture width and height in pixels
vegetation:              # tree layers, one species each; listed in their preset order
  - kind: conifer        # conifer, broadleaf, palm, bush, cactus or dead
    variants: 3          # different meshes generated for the layer
    size: 0.04           # instance height, in planet radii
    spacing: 0.05        # least distance between sites on the unit sphere (>= 0.00864)
    count: 800           # at most this many instances (leave out: all that pass)
    density: 1.0         # probability of keeping a site that passes
    height: [0.3, 0.8]   # band of height above sea level (height units)
    max_slope: 35        # steepest ground, in degrees
    latitude: [20, 80]   # band of |latitude|, in degrees
    moisture: [-1, 1]    # band of the moisture noise (-1..1: any)
    biomes: [frost, heath]  # only on faces of these biomes (the climate's names, rock, ocean)
    material: foliage    # multiplies the vertex colours
    foliage: "#2f6b3a"   # needle colour (sRGB), instead of the species' own (leave out: its own)
    bark: "#5a3d28"      # trunk and branch colour (leave out: the species' own)
    clearance: 0.02      # least distance (planet radii) to the ground layers placed before this one
    clusters: 3          # gather into patches: a noise density of this frequency (leave out: even)
  - {kind: broadleaf, height: [0.05, 0.4], latitude: [0, 60], size: 0.035}  # lowland trees
  - {kind: bush, height: [0.02, 0.6], size: 0.018, spacing: 0.07, moisture: [-1, 0.2]}  # dry scrub
rocks:                   # one layer of rocks aligned to the ground
  enabled: true          # false: no rocks
  variants: 3            # different rock meshes
  size: 0.008            # rock height, in planet radii
  spacing: 0.06          # least distance between rocks on the unit sphere
  count: 600             # at most this many
  density: 0.8           # probability of keeping a site that passes
  height: [0.0, 2.0]     # band of height above sea level
  max_slope: 60          # steepest ground, in degrees
  latitude: [0, 90]      # band of |latitude|, in degrees
  moisture: [-1, 1]      # band of the moisture noise
  biomes: [heath, frost, rock]  # only on faces of these biomes (leave out: any)
  material: rock         # the built-in rock material
  color: "#7d7670"       # rock colour (sRGB; leave out: the stock grey)
  clearance: 0.02        # least distance (planet radii) to every tree, bush and cactus
  clusters: 5            # gathered in patches by a noise density (leave out: an even spread)
  by_biome:              # colour and size of the rocks standing in these biomes (needs a climate)
    heath: {color: "#8a6a4a", size: 0.01}
clouds:                  # puffs in a shell above the highest terrain
  enabled: true          # false: no clouds
  variants: 4            # different cloud meshes
  spacing: 0.3           # least distance between cloud centres
  coverage: 0.4          # share of sites with a cloud (gathered by a noise field)
  radius: 1.22           # shell radius, in planet radii (raised above the terrain)
  size: 0.16             # cloud length, in planet radii
  material: cloud        # translucent white by default
ring:                    # a ring of instanced rocks
  enabled: true          # false: no ring
  variants: 4            # different ring rock meshes
  edges: [1.5, 1.75, 1.82, 2.2]  # band edges in planet radii, increasing
  density: [1.0, 0.0, 0.7]       # relative density per band (0: a gap)
  count: 2000            # number of ring rocks
  thickness: 0.01        # Gaussian sigma, in planet radii
  tilt: 15.0             # ring plane tilt, in degrees
  size_range: [0.004, 0.03]  # rock diameters, in planet radii
  size_exponent: 3.0     # power-law exponent of sizes
  material: ring         # the built-in ring material
output:                  # what files a bake writes, for which engine
  target: generic        # generic, web, unity, unreal, godot, blender (planetbake targets)
  formats: [glb]         # glb, gltf, usda, usdc and/or usdz [default: the target's]
  lod_files: true        # glTF: also planet_LOD0.glb, planet_LOD1.glb, ...
  instancing: gpu        # gpu (EXT_mesh_gpu_instancing) or nodes (one node per instance)
  compress: none         # none or meshopt (EXT_meshopt_compression) [default: the target's]
  quantize: false        # KHR_mesh_quantization positions, normals, instances [default: the target's]
  asset_lods: [1.0, 0.5, 0.25]  # face ratio of each asset LOD (assets/<kind>_<variant>)
  colliders: true        # collision proxies of the planet and every prototype (README: Colliders)
  collider_faces: 20480  # the planet proxy's face budget: the finest icosphere level within it
  maps:                  # surface maps in maps/ (README: Maps); off when absent
    kinds: [height, normal, color]  # 16-bit height, object-space normals, sRGB palette colour
    projection: equirect # equirect (2:1, longitude 0 at the left edge) or cube (px nx py ny pz nz)
    size: 256            # width in pixels: equirect 256 x 128, a cube face 256 x 256
  tiles:                 # hex tiles with adjacency, tiles.json + tiles.glb (README: Tiles); off when absent
    level: 4             # the dual of the level-n icosphere: 10 * 4^n + 2 tiles, 12 pentagons (ids 0..11)
    style: thick         # flat: fans on the displaced surface; thick: prisms stepped by altitude
