"""GLSL sources, installed as the package `viewer.shaders` (see pyproject.toml)."""
