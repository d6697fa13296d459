"""Generators of the built-in scenes (written as GLB, so both halves read the same bytes)."""
