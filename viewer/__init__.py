"""A glTF 2.0 / OBJ viewer with a deferred shading pipeline whose renderer runs headless."""

__version__ = "0.1.0"
