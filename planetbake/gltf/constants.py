"""glTF 2.0 enumerations, once: component types, accessor types, buffer-view
targets, primitive modes, sampler filters and wraps, the GLB container's magic.

The writer, the reader and the schema check all take their numbers from here,
so they cannot disagree on one.
"""

from __future__ import annotations

import numpy as np

# Accessor componentType -> little-endian numpy dtype (glTF 2.0 section 3.6.2.2).
BYTE, UNSIGNED_BYTE, SHORT, UNSIGNED_SHORT, UNSIGNED_INT, FLOAT = (
    5120, 5121, 5122, 5123, 5125, 5126
)  # fmt: skip
COMPONENT_DTYPES: dict[int, np.dtype] = {
    BYTE: np.dtype("<i1"),
    UNSIGNED_BYTE: np.dtype("<u1"),
    SHORT: np.dtype("<i2"),
    UNSIGNED_SHORT: np.dtype("<u2"),
    UNSIGNED_INT: np.dtype("<u4"),
    FLOAT: np.dtype("<f4"),
}
COMPONENT_TYPES = tuple(COMPONENT_DTYPES)
INDEX_COMPONENT_TYPES = (UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT)
# Normalized integers to float, section 3.11 (signed ones clamp at -1).
NORMALIZE_DIVISORS = {BYTE: 127.0, UNSIGNED_BYTE: 255.0, SHORT: 32767.0, UNSIGNED_SHORT: 65535.0}

# Accessor type -> components per element.
TYPE_WIDTHS: dict[str, int] = {
    "SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16
}  # fmt: skip
ACCESSOR_TYPES = tuple(TYPE_WIDTHS)

# bufferView.target
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
TARGETS = (ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER)

# primitive.mode
POINTS, LINES, LINE_LOOP, LINE_STRIP, TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN = range(7)
MODES = tuple(range(7))

# Samplers
NEAREST, LINEAR = 9728, 9729
NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST = 9984, 9985
NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR = 9986, 9987
CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT = 33071, 33648, 10497
MAG_FILTERS = (NEAREST, LINEAR)
MIN_FILTERS = (NEAREST, LINEAR, *range(9984, 9988))
WRAPS = (CLAMP_TO_EDGE, MIRRORED_REPEAT, REPEAT)

# GLB container
GLB_MAGIC = b"glTF"
CHUNK_JSON = b"JSON"
CHUNK_BIN = b"BIN\0"

# The planet's biome index per vertex (an application attribute: the leading
# underscore) and the mesh ``extras`` key naming the indices, in order.
BIOME_ATTRIBUTE = "_BIOME"
BIOMES_KEY = "biomes"
# A river ribbon corner's distance to its river's mouth (TriMesh.flow), float per vertex.
FLOW_ATTRIBUTE = "_FLOW"

# The node ``extras`` key holding a planetbake Role (planet, ocean, ground, ...).
ROLE_KEY = "role"
# The node ``extras`` key holding the LOD level a node draws (0 the most detailed),
# on every level of a LOD group whatever the layout (targets' ``gltf_lods``), so
# that readers find the levels by record, never by a ``_LOD<n>`` name.
LOD_KEY = "lod"
