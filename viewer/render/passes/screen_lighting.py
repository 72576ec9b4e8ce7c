"""The screen-filling lighting pass: ambient, directional light, emission and background.

Each term is compiled in only when the settings enable it and the scene has it (Pass.terms):
a scene without directional lights runs a shader without the directional loop."""

from __future__ import annotations

import moderngl

from viewer.render.framegraph import DISABLED, NOT_NEEDED, Pass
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

    def terms(self, traits, settings):
        light = settings.lighting
        return {
            "ambient": (DISABLED, "lighting.ambient = false") if not light.ambient
            else (NOT_NEEDED, "the scene's ambient light is 0") if traits.ambient_radiance <= 0 else None,
            "directional": (DISABLED, "lighting.directional = false") if not light.directional
            else (NOT_NEEDED, "the scene has no directional light") if traits.directional_lights == 0 else None,
            "emission": None if traits.emissive else (NOT_NEEDED, "no material is emissive"),
        }

    def execute(self, frame: FrameContext) -> None:
        on = frame.terms_on(self.name) if frame.plan is not None else ("ambient", "directional", "emission")
        program = frame.shaders.program("fullscreen.vert", "deferred_ambient.frag", {t.upper(): 1 for t in on})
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
