"""Post-process antialiasing on the tone-mapped image: FXAA everywhere, or only where the
G-buffer has a geometric edge (`aa.mode = mask`, shaders/fxaa.frag with MASK)."""

from __future__ import annotations

import moderngl

from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply, bind_gbuffer


def aa_output(settings) -> str:
    return "ldr" if settings.aa.mode == "none" else "ldr_aa"


def edge_uniforms(settings) -> dict:
    return {"u_depth_edge": float(settings.aa.depth_edge), "u_normal_edge": float(settings.aa.normal_edge)}


class EdgeMaskPass(Pass):
    name = "edge_mask"
    summary = "geometric edges of the G-buffer (depth and normal discontinuities)"

    def io(self, settings):
        return ("vdepth", "normal"), ("aa_edges",)

    def execute(self, frame: FrameContext) -> None:
        program = frame.shaders.program("fullscreen.vert", "edge_mask.frag")
        frame.pool.framebuffer(("aa_edges",)).use()
        frame.ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        bind_gbuffer(frame, program)
        apply(program, edge_uniforms(frame.settings))
        frame.helpers.fullscreen(program)


class AntialiasPass(Pass):
    name = "antialias"
    summary = "FXAA 3.11-style edge antialiasing of the tone-mapped image"

    def io(self, settings):
        mask = ("aa_edges",) if settings.aa.mode == "mask" else ()
        return ("ldr",) + mask, ("ldr_aa",)

    def disabled(self, settings):
        return "aa.mode = none" if settings.aa.mode == "none" else None

    def execute(self, frame: FrameContext) -> None:
        mode = frame.settings.aa.mode
        program = frame.shaders.program("fullscreen.vert", "fxaa.frag", {"MASK": 1} if mode == "mask" else {})
        frame.pool.framebuffer(("ldr_aa",)).use()
        frame.ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        ldr = frame.pool.texture("ldr")
        ldr.filter = (moderngl.LINEAR, moderngl.LINEAR)
        ldr.use(0)
        if mode == "mask":
            frame.pool.texture("aa_edges").use(1)
        w, h = frame.size
        apply(program, {"u_ldr": 0, "u_edges": 1, "u_rcp": (1.0 / w, 1.0 / h)})
        frame.helpers.fullscreen(program)
        ldr.filter = (moderngl.NEAREST, moderngl.NEAREST)
