"""Post-process antialiasing on the tone-mapped image: FXAA everywhere, or only where the
G-buffer has a geometric edge (`aa.mode = mask`).

The mask is a depth test, not a branch: software GL runs a shader whole whatever it branches on,
but skips the pixels that fail an early depth test. So with the mask the pass turns the edges
into a depth target (1 on and next to an edge), copies the image, and draws FXAA over the copy
depth-tested against that target (shaders/fxaa.frag): the same picture for a fraction of the work.
"""

from __future__ import annotations

from viewer.render.bindings import linear
from viewer.render.framegraph import Stage
from viewer.render.fullscreen import DepthMask, FullscreenPass, draw_fullscreen
from viewer.render.registry import register_pass
from viewer.render.targets import TargetDesc
from viewer.render.views import View


@register_pass
class EdgeMaskPass(FullscreenPass):
    name = "edge_mask"
    summary = "geometric edges of the G-buffer (depth and normal discontinuities)"
    order = Stage.LDR_EFFECTS
    views = (View("aa_mask", "the geometric edges that aa.mode = mask smooths", "aa_edges", "MODE_AA_MASK"),)
    shader = "edge_mask.frag"
    output = "aa_edges"

    def targets(self, settings, traits):
        return {"aa_edges": TargetDesc(1, "f1")}

    def io(self, settings):
        return ("vdepth", "normal"), ("aa_edges",)

    def uniforms(self, frame):
        a = frame.settings.aa
        return {"u_depth_edge": float(a.depth_edge), "u_normal_edge": float(a.normal_edge)}


@register_pass
class AntialiasPass(FullscreenPass):
    name = "antialias"
    summary = "FXAA 3.11-style edge antialiasing of the tone-mapped image"
    order = Stage.LDR_EFFECTS + 10
    shader = "fxaa.frag"
    output = "ldr_aa"

    def targets(self, settings, traits):
        return {"ldr_aa": TargetDesc(4, "f1"), "aa_mask_depth": TargetDesc(1, "f4", depth=True)}

    def io(self, settings):
        if settings.aa.mode == "mask":
            return ("@final", "aa_edges"), ("ldr_aa", "aa_mask_depth")
        return ("@final",), ("ldr_aa",)

    def publish(self, settings):
        return {"final": "ldr_aa"}

    def disabled(self, settings):
        return "aa.mode = none" if settings.aa.mode == "none" else None

    def not_needed(self, traits, settings):
        return "the still frame is supersampled by refinement instead" if traits.refining else None

    def inputs(self, frame):
        return {"u_ldr": linear(frame.alias("final"))}

    def uniforms(self, frame):
        w, h = frame.size
        return {"u_rcp": (1.0 / w, 1.0 / h)}

    def execute(self, frame) -> None:
        if frame.settings.aa.mode != "mask":
            return super().execute(frame)
        draw_fullscreen(frame, self.shader, defines={"GROW_MASK": 1}, inputs={"u_edges": "aa_edges"},
                        write_depth="aa_mask_depth")
        pool = frame.pool
        pool.ctx.copy_framebuffer(pool.framebuffer(("ldr_aa",)), pool.framebuffer((frame.alias("final"),)))
        draw_fullscreen(frame, self.shader, inputs=self.inputs(frame), fbo=pool.framebuffer(("ldr_aa",), "aa_mask_depth"),
                        uniforms=self.uniforms(frame), mask=DepthMask("aa_mask_depth", "<", 0.5))
