"""What a frame calls for, as the frame plan asks it: the scene's lights, materials and motion,
the camera's motion, the arrays handed in, and whether the render size differs from the output.

The material part scans textures (and the shadow cascades frame the default view), so it is computed once per scene and kept in a weak map keyed
by the scene object (a copy of a scene is another key, and a scene that goes away takes its entry
with it); it is recomputed if the scene's lists of materials, meshes or instances change length.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from viewer.render.gbuffer import lighting_features
from viewer.render.gpu.gpu_scene import OPAQUE_MODES
from viewer.render.lighting.brightness import material_bounds
from viewer.render.lighting.shadow_fit import auto_cascades
from viewer.scene.transforms import box_corners


@dataclass(frozen=True)
class SceneTraits:
    point_lights: int = 0
    spot_lights: int = 0
    directional_lights: int = 0
    emissive: bool = False
    blended: bool = False
    transmissive: bool = False  # a surface on screen lets light through (KHR_materials_transmission)
    triangles: int = 0
    # For the bloom bound (viewer/render/lighting/brightness.py): max-channel light and material extremes.
    directional_irradiance: float = 0.0  # sum over directional lights of colour * intensity
    ambient_radiance: float = 0.0
    albedo_max: float = 0.0
    roughness_min: float = 1.0
    animated: bool = False  # meshes move (animated nodes, skins, morph weights); moving lights alone do not count
    can_animate: bool = False  # some mesh of the scene ever moves (whether or not it does this frame)
    bakeable: bool = False  # its AO can be baked into a lightmap (viewer/scene/baked_ao.py: still, not deformed)
    camera_moving: bool = False  # the camera moved since the previous frame (or a shutter was given)
    inputs: frozenset = frozenset()  # names of arrays handed to render(..., inputs=...)
    upscaled: bool = False  # the render size differs from the output size
    render_scale: float = 1.0  # render size / output size (the smaller of the two axes; dynamic resolution)
    software: bool = True  # the GL is a software rasteriser (llvmpipe): its costs are not a GPU's
    refining: bool = False  # a still frame: jittered frames are being averaged (render(refine=True))
    shadow_cascades: int = 1  # what shadows.cascades = 0 (automatic) gives, from the default view's depth range
    scene_on_screen: bool = False  # the still scene's bounds project inside the frame: nothing lies just off screen
    environment_map: bool = False  # the distant light varies with direction (needs a prefiltered map)
    environment_size: tuple = (1, 1)  # its texels, as the source texture holds them
    material_features: frozenset = frozenset()  # the drawn materials' extensions (Material.features())
    featureless_materials: bool = False  # some drawn material has no lighting feature (gbuffer.splits_by_feature)

    @property
    def moving(self) -> bool:
        """Whether anything moves on screen: animated meshes, or the camera."""
        return self.animated or self.camera_moving

    @property
    def punctual_lights(self) -> int:
        return self.point_lights + self.spot_lights

    @classmethod
    def of(cls, scene, inputs=(), camera_moving: bool = False, upscaled: bool = False, render_scale: float = 1.0,
           software: bool = True,
           refining: bool = False, animated: bool | None = None, environment=None,
           environment_intensity: float = 1.0, camera=None) -> "SceneTraits":
        """`environment`: the viewer.scene.environment.Environment that lights the frame (None:
        the scene's ambient colour, uniform), scaled by `environment_intensity`. `camera`: the
        frame's FrameCamera, if known (whether the scene is all on screen)."""
        rig = scene.light_rig
        rig_spots = int(rig.is_spot.sum()) if rig is not None else 0
        rig_points = len(rig) - rig_spots if rig is not None else 0
        # Bounds over the clip: a light whose intensity or colour animates counts at its brightest.
        brightest: dict = {}
        for l in scene.lights_over_clip():
            key = (l.node, l.source) if l.node is not None else id(l)
            if key not in brightest or max(l.color) * l.intensity > max(brightest[key].color) * brightest[key].intensity:
                brightest[key] = l
        lit = [l for l in brightest.values() if l.intensity > 0]
        return cls(
            point_lights=rig_points + sum(1 for l in lit if l.type == "point"),
            spot_lights=rig_spots + sum(1 for l in lit if l.type == "spot"),
            directional_lights=sum(1 for l in lit if l.type == "directional"),
            directional_irradiance=sum(max(l.color) * l.intensity for l in lit if l.type == "directional"),
            ambient_radiance=(float(max(scene.ambient_color)) * float(scene.ambient_intensity) if environment is None
                              else environment.max_radiance) * float(environment_intensity),
            environment_map=environment is not None and not environment.uniform,
            environment_size=environment.texture_size if environment is not None else (1, 1),
            triangles=scene.triangle_count,
            animated=scene.geometry_animated if animated is None else bool(animated),
            can_animate=bool(scene.geometry_animated),
            camera_moving=bool(camera_moving),
            inputs=frozenset(inputs),
            upscaled=bool(upscaled),
            render_scale=min(float(render_scale), 1.0),
            software=bool(software),
            refining=bool(refining),
            scene_on_screen=camera is not None and not scene.geometry_animated and bounds_on_screen(scene, camera),
            **{**material_traits(scene), **transmission_traits(scene, camera)},
        )


def transmission_traits(scene, camera) -> dict:
    """Whether a transmissive surface is on screen: its instances' rest bounds against the
    frustum (with a camera and geometry at rest; else any drawn one counts). Off screen, the
    frame needs no copy of itself."""
    if not material_traits(scene)["transmissive"] or camera is None or scene.geometry_animated:
        return {}
    from viewer.render.camera import frustum_planes

    placed = [i for i in scene.instances
              if len(scene.meshes[i.mesh].positions) and scene.materials[scene.meshes[i.mesh].material].transmissive]
    if not placed:
        return {"transmissive": False}
    world = scene.rest_corners(placed)
    rel = np.concatenate([world - np.asarray(camera.position, np.float64), np.ones((*world.shape[:2], 1))], axis=2)
    planes = frustum_planes(np.asarray(camera.view_proj_rel, np.float64))
    inside = np.einsum("kcj,pj->kcp", rel, planes) >= 0  # (K, 8, 6)
    visible = ~np.any(np.all(~inside, axis=1), axis=1)  # culled: all eight corners outside one plane
    return {"transmissive": bool(visible.any())}


def bounds_on_screen(scene, camera) -> bool:
    """Whether the scene's world bounds (all eight corners, in front of the camera) project inside
    the frame: then no geometry lies beyond the screen's edges."""
    corners = box_corners(*scene.bounds())
    clip = np.c_[corners - np.asarray(camera.position, np.float64), np.ones(8)] @ np.asarray(camera.view_proj_rel, np.float64).T
    w = clip[:, 3]
    return bool(np.all(w > 0.0) and np.all(np.abs(clip[:, :2]) <= w[:, None]))


def scale_between(render_size, size) -> float:
    """The render scale that SceneTraits.render_scale holds: render size over output size."""
    return min(render_size[0] / max(size[0], 1), render_size[1] / max(size[1], 1))


_MATERIAL_TRAITS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def material_traits(scene) -> dict:
    """The traits that follow from the scene's content alone, computed once per scene: emission,
    blending, the bloom bound's extremes, the automatic cascade count, whether AO can be baked."""
    key = (len(scene.materials), len(scene.meshes), len(scene.instances), scene.variant)
    cached = _MATERIAL_TRAITS.get(scene)
    if cached is None or cached[0] != key:
        used = scene.materials_over_clip(sorted({scene.meshes[i.mesh].material for i in scene.instances}))
        albedo, rough = material_bounds(scene)
        from viewer.scene.baked_ao import bakeable

        cached = (key, {"emissive": any(m.is_emissive for m in used), "blended": any(m.alpha_mode == "BLEND" for m in used),
                        "transmissive": any(m.transmissive for m in used),
                        "material_features": frozenset(f for m in used for f in m.features()),
                        "featureless_materials": any(not lighting_features(m.features()) for m in used if m.draw_mode in OPAQUE_MODES),
                        "albedo_max": albedo, "roughness_min": rough, "shadow_cascades": auto_cascades(scene),
                        "bakeable": bakeable(scene)})
        _MATERIAL_TRAITS[scene] = cached
    return cached[1]
