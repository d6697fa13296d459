"""Scenes: glTF loading, conversion to Mitsuba, the built-in scene registry and their builders."""
