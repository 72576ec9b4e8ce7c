"""The G-buffer pass: every opaque and alpha-tested mesh once, all targets at once (MRT)."""

from __future__ import annotations

import moderngl
import numpy as np

from viewer.render import gbuffer
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.gpu.gl_raw import stencil_write
from viewer.render.gpu.gpu_scene import OPAQUE_MODES, set_uniforms
from viewer.render.passes import feature_split
from viewer.render.graph.registry import register_pass
from viewer.render.graph.views import View
from viewer.scene import transforms


def refine_lod_bias(frame) -> float:
    """The textures' LOD bias of a still frame being refined (shaders/common/material.glsl); none
    where the still frames keep the pixel centre (render.refine_subpixel = false)."""
    if not (frame.refining and frame.settings.render.refine_subpixel):
        return 0.0
    return -0.5 * float(np.log2(min(frame.refine_index + 1, max(frame.refine_frames, 1))))


@register_pass
class GBufferPass(Pass):
    name = "gbuffer"
    summary = "rasterise the scene once into every G-buffer target"
    order = Stage.GEOMETRY
    views = (
        View("albedo", "base colour (sRGB-encoded, as stored)", "albedo", "MODE_ALBEDO", overlay_slot=1),
        View("normal", "world-space shading normal, xyz as rgb", "normal", "MODE_NORMAL", overlay_slot=2),
        View("depth", "linear view depth, near to far as black to white", "vdepth", "MODE_DEPTH", overlay_slot=3),
        View("position", "world position rebuilt from depth, within the scene's bounds", "vdepth", "MODE_POSITION",
             overlay_slot=4),
        View("metallic", "metallic", "material", "MODE_METALLIC", overlay_slot=5),
        View("roughness", "roughness", "material", "MODE_ROUGHNESS", overlay_slot=6),
        View("emissive", "emitted radiance, tone-mapped", "emissive", "MODE_EMISSIVE", overlay_slot=7),
        View("velocity", "screen motion: direction as hue, length as brightness", "velocity", "MODE_VELOCITY"),
    )

    def targets(self, settings, traits):
        features = traits.material_features if traits is not None else frozenset()
        return {**{t.name: gbuffer.target_desc(t, features) for t in gbuffer.GBUFFER}, "depth": gbuffer.depth_desc(settings, traits)}

    def io(self, settings):
        return (), tuple(t.name for t in gbuffer.active_targets(settings)) + ("depth",)

    def optional_writes(self, settings):
        return ("velocity",)

    def traits_io(self, traits, settings):
        return (), gbuffer.feature_targets(traits.material_features)  # the scene's material features

    def why_runs(self, traits, settings):
        # Not skipped without triangles: lighting, light volumes and the edge mask read (and
        # depth-test against) the G-buffer, so it is cleared to sky, which costs only the clear.
        if traits.triangles == 0:
            return "the scene has no triangles: the targets are only cleared, to sky"
        text = gbuffer.describe_features(traits.material_features)
        if text and gbuffer.splits_by_feature(settings, traits):
            text += ("; the depth target carries a stencil bit, 1 where the material has a lighting feature, so "
                     "that lighting runs each program on its own pixels")
        return text

    def execute(self, frame) -> None:
        names = tuple(t.name for t in gbuffer.active_targets(frame.settings, frame.live))
        frame.shaders.register("gbuffer_outputs", gbuffer.glsl_outputs(frame.settings, frame.live))
        defines = {"GB_LAYOUT": "_".join(names), **gbuffer.feature_defines(frame.plan.traits.material_features)}
        # (one program per layout, material features and material textures)
        fbo = frame.pool.framebuffer(names, "depth")
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=frame.camera.depth_clear)
        if not frame.scene.instances:
            frame.stats["gbuffer_draws"] = 0
            return
        ctx = frame.ctx
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = frame.camera.depth_nearer
        velocity = "velocity" in names
        if velocity:
            defines["MOTION_VECTORS"] = 1  # mesh.vert works out last frame's positions only then
        uniforms = {"u_cam_forward": tuple(frame.camera.forward), "u_viewport": tuple(float(v) for v in frame.size)}
        lod_bias = refine_lod_bias(frame)
        if lod_bias != 0.0:
            defines["LOD_BIAS"] = 1
            uniforms["u_lod_bias"] = lod_bias
        if velocity:
            uniforms["u_jitter"] = tuple(float(v) for v in frame.camera.jitter)
            uniforms["u_prev_view_proj"] = transforms.gl_bytes(frame.motion.previous_view_proj_rel)
        with feature_split.stencil_written(frame, fbo) as marking:  # the feature mask, where the frame splits
            frame.stats["gbuffer_draws"] = frame.gpu.draw(
                lambda textures: frame.shaders.program("mesh.vert", "gbuffer.frag", {**defines, **textures}),
                frame.camera, frame.settings, frame.pose, OPAQUE_MODES,
                previous=frame.motion.previous_pose if velocity else None, prepare=lambda p: set_uniforms(p, uniforms),
                per_material=(lambda mat: stencil_write(feature_split.stencil_ref(mat))) if marking else None)
