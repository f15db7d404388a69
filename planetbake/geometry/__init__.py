"""Pure array geometry: icospheres, flat shading, normals."""
