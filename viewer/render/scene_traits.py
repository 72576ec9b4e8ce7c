"""What a frame calls for, as the frame plan asks it: the scene's lights, materials and motion,
the camera's motion, the arrays handed in, and whether the render size differs from the output.

The material part scans textures, so it is computed once per scene and kept in a weak map keyed
by the scene object (a copy of a scene is another key, and a scene that goes away takes its entry
with it); it is recomputed if the scene's lists of materials, meshes or instances change length.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

from viewer.render.brightness import material_bounds


@dataclass(frozen=True)
class SceneTraits:
    point_lights: int = 0
    spot_lights: int = 0
    directional_lights: int = 0
    emissive: bool = False
    blended: bool = False
    triangles: int = 0
    # For the bloom bound (viewer/render/brightness.py): max-channel light and material extremes.
    directional_irradiance: float = 0.0  # sum over directional lights of colour * intensity
    ambient_radiance: float = 0.0
    albedo_max: float = 0.0
    roughness_min: float = 1.0
    animated: bool = False  # meshes move (animated nodes, skins, morph weights); moving lights alone do not count
    camera_moving: bool = False  # the camera moved since the previous frame (or a shutter was given)
    inputs: frozenset = frozenset()  # names of arrays handed to render(..., inputs=...)
    upscaled: bool = False  # the render size differs from the output size
    software: bool = True  # the GL is a software rasteriser (llvmpipe): its costs are not a GPU's
    refining: bool = False  # a still frame: jittered frames are being averaged (render(refine=True))

    @property
    def moving(self) -> bool:
        """Whether anything moves on screen: animated meshes, or the camera."""
        return self.animated or self.camera_moving

    @property
    def punctual_lights(self) -> int:
        return self.point_lights + self.spot_lights

    @classmethod
    def of(cls, scene, inputs=(), camera_moving: bool = False, upscaled: bool = False, software: bool = True,
           refining: bool = False, animated: bool | None = None) -> "SceneTraits":
        rig = scene.light_rig
        rig_spots = int(rig.is_spot.sum()) if rig is not None else 0
        rig_points = len(rig) - rig_spots if rig is not None else 0
        lit = [l for l in scene.lights if l.intensity > 0]
        return cls(
            point_lights=rig_points + sum(1 for l in lit if l.type == "point"),
            spot_lights=rig_spots + sum(1 for l in lit if l.type == "spot"),
            directional_lights=sum(1 for l in lit if l.type == "directional"),
            directional_irradiance=sum(max(l.color) * l.intensity for l in lit if l.type == "directional"),
            ambient_radiance=float(max(scene.ambient_color)) * float(scene.ambient_intensity),
            triangles=scene.triangle_count,
            animated=scene.geometry_animated if animated is None else bool(animated),
            camera_moving=bool(camera_moving),
            inputs=frozenset(inputs),
            upscaled=bool(upscaled),
            software=bool(software),
            refining=bool(refining),
            **material_traits(scene),
        )


_MATERIAL_TRAITS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def material_traits(scene) -> dict:
    """The material part of the traits: emission, blending and the bloom bound's extremes."""
    key = (len(scene.materials), len(scene.meshes), len(scene.instances))
    cached = _MATERIAL_TRAITS.get(scene)
    if cached is None or cached[0] != key:
        used = [scene.materials[m] for m in {scene.meshes[i.mesh].material for i in scene.instances}]
        albedo, rough = material_bounds(scene)
        cached = (key, {"emissive": any(m.is_emissive for m in used), "blended": any(m.alpha_mode == "BLEND" for m in used),
                        "albedo_max": albedo, "roughness_min": rough})
        _MATERIAL_TRAITS[scene] = cached
    return cached[1]
