"""Procedurally generated built-in scenes, each written as a GLB (glTF 2.0 binary)."""
