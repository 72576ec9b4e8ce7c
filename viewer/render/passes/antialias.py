"""Post-process antialiasing on the tone-mapped image: FXAA everywhere, or only where the
G-buffer has a geometric edge (`aa.mode = mask`, shaders/fxaa.frag with MASK)."""

from __future__ import annotations

from viewer.render.bindings import linear
from viewer.render.framegraph import Stage
from viewer.render.fullscreen import FullscreenPass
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
        return {"ldr_aa": TargetDesc(4, "f1")}

    def io(self, settings):
        mask = ("aa_edges",) if settings.aa.mode == "mask" else ()
        return ("@final",) + mask, ("ldr_aa",)

    def publish(self, settings):
        return {"final": "ldr_aa"}

    def disabled(self, settings):
        return "aa.mode = none" if settings.aa.mode == "none" else None

    def defines(self, frame):
        return {"MASK": 1} if frame.settings.aa.mode == "mask" else {}

    def inputs(self, frame):
        return {"u_ldr": linear(frame.alias("final")), "u_edges": "aa_edges"}

    def uniforms(self, frame):
        w, h = frame.size
        return {"u_rcp": (1.0 / w, 1.0 / h)}
