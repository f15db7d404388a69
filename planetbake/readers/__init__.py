"""Readers of the files planetbake writes, for the checks and the preview renderer.

They read bytes back from disk (never the in-memory Scene), so what is checked
and drawn is what a user will get.
"""
