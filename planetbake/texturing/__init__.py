"""Texturing: UV unwrapping and baking vertex colours into images."""
