"""The G-buffer pass: every opaque and alpha-tested mesh once, all targets at once (MRT)."""

from __future__ import annotations

import moderngl

from viewer.render import gbuffer
from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply
from viewer.scene import transforms

OPAQUE_MODES = ("OPAQUE", "MASK")  # BLEND is drawn after lighting by the transparent pass


class GBufferPass(Pass):
    name = "gbuffer"
    summary = "rasterise the scene once into every G-buffer target"

    def io(self, settings):
        return (), tuple(t.name for t in gbuffer.active_targets(settings)) + ("depth",)

    def optional_writes(self, settings):
        return ("velocity",)

    def not_needed(self, traits, settings):
        return "the scene has no triangles" if traits.triangles == 0 else None

    def execute(self, frame: FrameContext) -> None:
        names = tuple(t.name for t in gbuffer.active_targets(frame.settings, frame.live))
        frame.shaders.register("gbuffer_outputs", gbuffer.glsl_outputs(frame.settings, frame.live))
        defines = {"GB_LAYOUT": "_".join(names)}  # one program per layout
        program = frame.shaders.program("mesh.vert", "gbuffer.frag", defines)
        fbo = frame.pool.framebuffer(names, "depth")
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=frame.camera.depth_clear)
        ctx = frame.ctx
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = frame.camera.depth_nearer
        apply(program, {"u_cam_forward": tuple(frame.camera.forward), "u_viewport": tuple(float(v) for v in frame.size)})
        if "velocity" in names:
            apply(program, {"u_prev_view_proj": transforms.gl_bytes(frame.motion.previous_view_proj_rel)})
        frame.stats["gbuffer_draws"] = frame.gpu.draw(program, frame.camera, frame.settings, frame.matrices, OPAQUE_MODES,
                                                      previous=frame.motion.previous_matrices if "velocity" in names else None)
        ctx.disable(moderngl.CULL_FACE)
