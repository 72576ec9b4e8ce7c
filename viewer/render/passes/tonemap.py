"""HDR to display: exposure, tone mapping and sRGB encoding, last in the lit chain."""

from __future__ import annotations

import moderngl

from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply

TONEMAPS = {"aces": 0, "reinhard": 1, "none": 2}


class TonemapPass(Pass):
    name = "tonemap"
    summary = "exposure, tone mapping and sRGB encoding"

    def io(self, settings):
        return ("hdr",), ("ldr",)

    def execute(self, frame: FrameContext) -> None:
        program = frame.shaders.program("fullscreen.vert", "tonemap.frag")
        fbo = frame.pool.framebuffer(("ldr",))
        fbo.use()
        frame.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
        frame.pool.texture("hdr").use(0)
        r = frame.settings.render
        apply(program, {"u_hdr": 0, "u_exposure": float(r.exposure), "u_tonemap": TONEMAPS[r.tonemap]})
        frame.helpers.fullscreen(program)
