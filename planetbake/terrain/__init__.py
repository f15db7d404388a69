"""Terrain: the height function over the unit sphere and the altitude colour table."""
