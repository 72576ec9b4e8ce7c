"""Directional shadows: a cascaded shadow map for the brightest directional light.

Each frame the cascades are fitted to the view and the scene (viewer/render/lighting/shadow_fit.py) and
the opaque meshes are drawn depth-only into one column of a DEPTH32F atlas per cascade, with the
frame's depth convention (reversed Z where the G-buffer has it). The lighting passes then look
the map up (shaders/common/shadows.glsl) through the lighting inputs. Alpha-blended meshes cast
no shadow; alpha-masked ones cast as opaque (their texture is not read here).

The `shadow` view shows the key light's visibility per pixel, made by a small pass that runs
only for that view (and for `viewer bench shadows`, which compares it with ray-traced shadows).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import moderngl
import numpy as np

from viewer.render.graph.jitter import r2_offset
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import draw_fullscreen
from viewer.render.gpu.gl_raw import GL_DEPTH_COMPONENT32F
from viewer.render.lighting.lighting_inputs import lit_directional, shadowed_light
from viewer.render.graph.registry import register_pass
from viewer.render.lighting.shadow_fit import MAX_CASCADES, fit_cascades, fit_scene
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View
from viewer.scene import transforms

TAPS = {"none": 1, "bilinear": 1, "pcf3": 4, "pcf4": 9}


def cascade_count(settings, traits) -> int:
    return int(settings.shadows.cascades) or int(traits.shadow_cascades)


MIN_SCALED_SIZE = 256  # a smaller map than this is not worth its blur while the view moves


def scene_wide(traits) -> bool:
    """Below full resolution (dynamic resolution: the view moves), a scene whose meshes stand
    still gets one cascade over its whole bounds instead of cascades fitted to the view: that map
    does not depend on the camera, so it is drawn once and kept while the light stays (the
    fitted cascades come back with the full-resolution frame when the view stops)."""
    return traits.render_scale < 1.0 and not traits.animated


def map_size(settings, traits) -> int:
    """Texels per side of a cascade: shadows.map_size, except for an animated scene below full
    resolution, whose map is drawn every frame: there it scales with the render size, so that a
    shadow texel covers as many pixels as at full resolution and the map costs what the frame can afford."""
    size = int(settings.shadows.map_size)
    if traits.render_scale >= 1.0 or scene_wide(traits):
        return size
    return max(min(size, MIN_SCALED_SIZE), int(round(size * traits.render_scale)))


def atlas_desc(settings, traits) -> TargetDesc:
    size = map_size(settings, traits)
    count = 1 if scene_wide(traits) else cascade_count(settings, traits)
    return TargetDesc(1, "f4", depth=True, fixed=(size * count, size), internal_format=GL_DEPTH_COMPONENT32F,
                      persistent=scene_wide(traits))


@dataclass
class ShadowInputs:
    """What the lighting passes bind this frame (frame.resources["shadow"])."""

    texture: moderngl.Texture
    uniforms: dict
    taps: int


@register_pass
class ShadowMapPass(Pass):
    name = "shadow_map"
    summary = "depth of the scene seen from the key directional light, one atlas column per cascade"
    order = Stage.GEOMETRY + 50

    def targets(self, settings, traits):
        return {"shadow_map": atlas_desc(settings, traits)}

    def io(self, settings):
        return (), ("shadow_map",)

    def publish(self, settings):
        return {"shadow_map": "shadow_map"}

    def disabled(self, settings):
        if not settings.shadows.enabled:
            return "shadows.enabled = false"
        if not settings.lighting.directional:
            return "lighting.directional = false"
        return None

    def not_needed(self, traits, settings):
        if traits.directional_lights == 0:
            return "the scene has no directional light"
        if traits.triangles == 0:
            return "the scene has no triangles to cast or receive"
        return None

    def why_runs(self, traits, settings):
        size = map_size(settings, traits)
        if scene_wide(traits):
            return (f"the brightest directional light casts: below full resolution (x{traits.render_scale:.2f}) one "
                    f"{size}x{size} cascade over the whole scene, {settings.shadows.filter} filtering, drawn once and "
                    "kept while the light and the meshes stay still")
        n = cascade_count(settings, traits)
        auto = " (automatic: the default view's depth range)" if not settings.shadows.cascades else ""
        scaled = f" (scaled with the render size, x{traits.render_scale:.2f})" if size != settings.shadows.map_size else ""
        return (f"the brightest directional light casts: {n} cascade{'s' if n > 1 else ''}{auto} of {size}x{size}{scaled}, "
                f"{settings.shadows.filter} filtering, fitted to the view every frame")

    def execute(self, frame) -> None:
        settings = frame.settings.shadows
        dirs = lit_directional(frame)
        if not dirs:  # the plan's traits said there is one; at this time it is off
            return
        key = shadowed_light(frame)
        atlas = frame.pool.texture("shadow_map")
        size = atlas.size[1]  # map_size(): the atlas is one cascade high
        count = atlas.size[0] // size
        cam = frame.camera
        bounds = frame.scene.pose_bounds(frame.pose) if frame.scene.geometry_animated else frame.scene.bounds()
        direction = dirs[key].direction
        kept = None
        if scene_wide(frame.plan.traits):
            anchor = 0.5 * (np.asarray(bounds[0], np.float64) + np.asarray(bounds[1], np.float64))
            fit = fit_scene(direction, bounds, size, cam.reversed_z, cam.position, anchor)
            kept = (id(frame.scene), tuple(np.round(np.asarray(direction, np.float64), 12)), tuple(anchor), size,
                    cam.reversed_z, frame.time if frame.scene.geometry_animated else 0.0)  # a paused pose may change
        else:
            fit = fit_cascades(cam, direction, bounds, count, size, cam.reversed_z)
        cascades = fit.cascades
        if kept is None or not frame.pool.is_current("shadow_map", kept):
            self._draw(frame, cascades, size)
            if kept is not None:
                frame.pool.mark_current("shadow_map", kept)
        else:
            frame.stats["shadow_draws"] = 0  # the scene-wide map still holds
        self._publish(frame, fit, atlas)

    def _draw(self, frame, cascades, size: int) -> None:
        cam = frame.camera
        fbo = frame.pool.framebuffer((), "shadow_map")
        fbo.use()
        fbo.clear(depth=cam.depth_clear)
        ctx = frame.ctx
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = cam.depth_nearer
        draws = 0
        for i, c in enumerate(cascades):
            ctx.viewport = (i * size, 0, size, size)
            light_cam = copy.copy(cam)
            light_cam.view_proj_rel = c.cull
            light_cam.gl_view_proj_rel = c.clip
            draws += frame.gpu.draw_positions("shadow_depth.frag", light_cam, frame.settings, frame.pose, cull=False)
        ctx.viewport = (0, 0, *frame.size)
        frame.stats["shadow_draws"] = draws

    @staticmethod
    def _publish(frame, fit, atlas) -> None:
        """The map and its matrices, for the lighting passes."""
        settings = frame.settings.shadows
        cam = frame.camera
        cascades = fit.cascades
        taps = TAPS[settings.filter]
        atlas.compare_func = "<=" if not cam.reversed_z else ">="
        linear = settings.filter != "none"
        atlas.filter = (moderngl.LINEAR, moderngl.LINEAR) if linear else (moderngl.NEAREST, moderngl.NEAREST)
        pad = MAX_CASCADES - len(cascades)
        far = [c.far for c in cascades] + [np.inf] * pad
        frame.resources["shadow"] = ShadowInputs(atlas, {
            "u_shadow_view": transforms.gl_bytes(fit.light_view),
            "u_cascade_uv": [tuple(float(v) for v in c.uv) for c in cascades] + [(0.0, 0.0, 0.0, 0.0)] * pad,
            "u_cascade_far": tuple(float(min(f, 3e38)) for f in far),
            "u_cascade_texel": tuple(float(c.texel) for c in cascades) + (1.0,) * pad,
            "u_shadow_depth_range": float(fit.depth_range),
            "u_cascades": len(cascades),
            "u_shadow_texel_uv": (1.0 / atlas.size[0], 1.0 / atlas.size[1]),
            "u_slope_bias": float(settings.slope_bias),
            "u_normal_offset": float(settings.normal_offset),
            "u_depth_sign": -1.0 if cam.reversed_z else 1.0,
            "u_shadow_kernel": shadow_kernel(frame.sample_index),
        }, taps)
        frame.stats["shadow_cascades"] = len(cascades)


def shadow_kernel(index: int) -> tuple[float, float, float, float]:
    """The PCF taps' turn and shift for frame `index` of a sequence (refinement, TAA): the R2
    sequence's point as an angle and a shift within a texel; frame 0 (every frame that is not one
    of a sequence) keeps the kernel as it is."""
    if index == 0:
        return (1.0, 0.0, 0.0, 0.0)
    u, v = r2_offset(index)
    angle = 2.0 * np.pi * u
    return (float(np.cos(angle)), float(np.sin(angle)), float(v - 0.5), float(((u + v) % 1.0) - 0.5))


@register_pass
class ShadowViewPass(Pass):
    """The key light's visibility per pixel, for the `shadow` view and the shadow bench."""

    name = "shadow_visibility"
    summary = "the key light's visibility per pixel from the shadow map (for the shadow view)"
    order = Stage.LIGHTING + 60
    views = (View("shadow", "visibility of the key directional light (its shadow map): white lit, black shadowed",
                  "shadow_visibility", "MODE_GREY"),)

    def targets(self, settings, traits):
        return {"shadow_visibility": TargetDesc(1, "f4")}

    def io(self, settings):
        return ("normal", "vdepth", "@shadow_map"), ("shadow_visibility",)

    def not_needed(self, traits, settings):
        return "the scene has no directional light" if traits.directional_lights == 0 else None

    def disabled(self, settings):
        return "shadows.enabled = false" if not settings.shadows.enabled else None

    def execute(self, frame) -> None:
        shadow = frame.resources.get("shadow")
        out = frame.pool.framebuffer(("shadow_visibility",))
        out.clear(1.0, 1.0, 1.0, 1.0)
        if shadow is None:
            return
        draw_fullscreen(frame, "shadow_visibility.frag", outputs=("shadow_visibility",),
                        defines={"SHADOWS": 1, "SHADOW_TAPS": shadow.taps},
                        binder_hook=lambda binder: frame.lighting.bind(frame, binder, ao=False))
