"""The screen-filling lighting pass: ambient, directional light, emission and background."""

from __future__ import annotations

import moderngl

from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply, bind_ao, bind_gbuffer, light_uniforms
from viewer.render.passes.ssao import ao_output, ssao_active

GBUFFER_READS = ("albedo", "normal", "material", "emissive", "vdepth")


class ScreenLightingPass(Pass):
    name = "screen_lighting"
    summary = "ambient (times AO), directional light and emission for every covered pixel"

    def io(self, settings):
        ao = (ao_output(settings),) if ssao_active(settings) else ()
        return GBUFFER_READS + ao, ("hdr",)

    def disabled(self, settings):
        t = settings.lighting.technique
        return f"lighting.technique = {t} shades everything in its own pass" if t == "forward" else None

    def execute(self, frame: FrameContext) -> None:
        program = frame.shaders.program("fullscreen.vert", "deferred_ambient.frag")
        fbo = frame.pool.framebuffer(("hdr",))
        fbo.use()
        ctx = frame.ctx
        ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
        bind_gbuffer(frame, program)
        bind_ao(frame, program, True)
        apply(program, frame.camera.uniforms(), light_uniforms(frame),
              {"u_background": tuple(float(c) for c in frame.settings.render.background),
               "u_ao_direct": bool(frame.settings.ssao.direct)})
        frame.helpers.fullscreen(program)
