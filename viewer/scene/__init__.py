"""Scene model, loaders and built-in scenes. No GL here."""

from viewer.scene.model import Camera, Instance, Light, Material, Mesh, Scene, Texture

__all__ = ["Camera", "Instance", "Light", "Material", "Mesh", "Scene", "Texture", "load_scene"]


def load_scene(spec: str) -> Scene:
    from viewer.scene.loader import load_scene as _load

    return _load(spec)
