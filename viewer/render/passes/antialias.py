"""Post-process antialiasing on the tone-mapped image: FXAA everywhere, only where the G-buffer
has a geometric edge (`aa.mode = mask`), or SMAA 1x (`aa.mode = smaa`, shaders/smaa.frag: luma
edges, blend weights from the area texture of viewer/render/gpu/smaa_area.py, neighbourhood blending).

The mask is a depth test, not a branch: software GL runs a shader whole whatever it branches on,
but skips the pixels that fail an early depth test. So with the mask the pass turns the edges
into a depth target (1 on and next to an edge), copies the image, and draws FXAA over the copy
depth-tested against that target (shaders/fxaa.frag): the same picture for a fraction of the work.
SMAA's edge stage makes such a mask too, with two levels: its weight search runs only on edge
pixels, its blending only on them and their neighbours.
"""

from __future__ import annotations

import moderngl
import numpy as np

from viewer.render.gpu.bindings import linear
from viewer.render.graph.framegraph import Stage
from viewer.render.graph.fullscreen import DepthMask, FullscreenPass, draw_fullscreen
from viewer.render.graph.registry import register_pass
from viewer.render.gpu.smaa_area import MAX_DISTANCE
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View


@register_pass
class EdgeMaskPass(FullscreenPass):
    name = "edge_mask"
    summary = "geometric edges of the G-buffer (depth and normal discontinuities)"
    order = Stage.LDR_EFFECTS
    views = (View("aa_mask", "the geometric edges that aa.mode = mask smooths (on their geometry side; the AA pass "
                             "grows them by a pixel)", "aa_edges", "MODE_AA_MASK"),)
    shader = "edge_mask.frag"
    output = "aa_edges"

    def targets(self, settings, traits):
        return {"aa_edges": TargetDesc(1, "f1")}

    def io(self, settings):
        return ("vdepth", "normal", "depth"), ("aa_edges",)

    def uniforms(self, frame):
        a = frame.settings.aa
        return {"u_depth_edge": float(a.depth_edge), "u_normal_edge": float(a.normal_edge)}

    def execute(self, frame) -> None:
        """Geometry pixels only, depth-tested to the G-buffer (software GL skips the sky's pixels
        only so): the sky side of a silhouette stays 0 here, and the AA pass's grown mask takes it
        in from the geometry side."""
        if not frame.pool.has("depth"):
            return super().execute(frame)
        frame.pool.framebuffer((self.output,)).clear(0.0, 0.0, 0.0, 0.0)  # colour only: the sky stays 0
        draw_fullscreen(frame, self.shader, inputs=self.inputs(frame), uniforms=self.uniforms(frame),
                        fbo=frame.pool.framebuffer((self.output,), "depth"),
                        mask=DepthMask("depth", frame.camera.depth_farther, frame.camera.depth_clear))


@register_pass
class AntialiasPass(FullscreenPass):
    name = "antialias"
    summary = "edge antialiasing of the tone-mapped image: FXAA 3.11-style, or SMAA 1x"
    order = Stage.LDR_EFFECTS + 10
    shader = "fxaa.frag"
    output = "ldr_aa"

    def __init__(self):
        self._area: moderngl.Texture | None = None  # SMAA's area texture, made on first use

    def targets(self, settings, traits):
        return {"ldr_aa": TargetDesc(4, "f1"), "aa_mask_depth": TargetDesc(1, "f4", depth=True),
                "smaa_edges": TargetDesc(2, "f1"), "smaa_weights": TargetDesc(4, "f1")}

    def io(self, settings):
        if settings.aa.mode == "mask":
            return ("@final", "aa_edges"), ("ldr_aa", "aa_mask_depth")
        if settings.aa.mode == "smaa":
            return ("@final",), ("ldr_aa", "aa_mask_depth", "smaa_edges", "smaa_weights")
        return ("@final",), ("ldr_aa",)

    def publish(self, settings):
        return {"final": "ldr_aa"}

    def disabled(self, settings):
        if settings.aa.mode == "taa":
            return "aa.mode = taa: temporal AA (the taa pass) instead"
        return "aa.mode = none" if settings.aa.mode == "none" else None

    def not_needed(self, traits, settings):
        return "the still frame is supersampled by refinement instead" if traits.refining else None

    def why_runs(self, traits, settings):
        return {"fxaa": "aa.mode = fxaa: FXAA on every pixel",
                "mask": "aa.mode = mask: FXAA depth-tested to the G-buffer's geometric edges",
                "smaa": "aa.mode = smaa: SMAA 1x, luma edges, weights from the area texture on edge pixels only, "
                        "blending on them and their neighbours (depth-tested masks)"}.get(settings.aa.mode)

    def inputs(self, frame):
        return {"u_ldr": linear(frame.alias("final"))}

    def uniforms(self, frame):
        w, h = frame.size
        return {"u_rcp": (1.0 / w, 1.0 / h)}

    def release(self) -> None:
        if self._area is not None:
            self._area.release()
            self._area = None

    def _area_texture(self, ctx) -> moderngl.Texture:
        if self._area is None:
            from viewer.render.gpu.smaa_area import area_table

            table = area_table(MAX_DISTANCE)
            self._area = ctx.texture(table.shape[1::-1], 2, np.ascontiguousarray(table, np.float16).tobytes(), dtype="f2")
            self._area.filter = (moderngl.NEAREST, moderngl.NEAREST)
        return self._area

    def smaa(self, frame, source: str) -> None:
        """SMAA 1x of the target `source` into ldr_aa (its three stages; see shaders/smaa.frag)."""
        pool = frame.pool
        threshold = {"u_threshold": float(frame.settings.aa.smaa_threshold)}
        draw_fullscreen(frame, "smaa.frag", defines={"EDGES": 1}, inputs={"u_ldr": source}, outputs=("smaa_edges",),
                        write_depth="aa_mask_depth", uniforms=threshold)
        pool.framebuffer(("smaa_weights",)).clear(0.0, 0.0, 0.0, 0.0)  # colour only: the mask's depth stays
        weights = pool.framebuffer(("smaa_weights",), "aa_mask_depth")
        draw_fullscreen(frame, "smaa.frag", defines={"WEIGHTS": 1, "MAX_DISTANCE": MAX_DISTANCE}, fbo=weights,
                        inputs={"u_edges": "smaa_edges", "u_area": self._area_texture(frame.ctx)},
                        mask=DepthMask("aa_mask_depth", "<", 0.75))
        pool.ctx.copy_framebuffer(pool.framebuffer(("ldr_aa",)), pool.framebuffer((source,)))
        draw_fullscreen(frame, "smaa.frag", defines={"BLEND": 1}, fbo=pool.framebuffer(("ldr_aa",), "aa_mask_depth"),
                        inputs={"u_ldr": source, "u_weights": "smaa_weights"}, mask=DepthMask("aa_mask_depth", "<", 0.25))

    def execute(self, frame) -> None:
        if frame.settings.aa.mode == "smaa":
            return self.smaa(frame, frame.alias("final"))
        if frame.settings.aa.mode != "mask":
            return super().execute(frame)
        draw_fullscreen(frame, self.shader, defines={"GROW_MASK": 1}, inputs={"u_edges": "aa_edges"},
                        write_depth="aa_mask_depth")
        pool = frame.pool
        pool.ctx.copy_framebuffer(pool.framebuffer(("ldr_aa",)), pool.framebuffer((frame.alias("final"),)))
        draw_fullscreen(frame, self.shader, inputs=self.inputs(frame), fbo=pool.framebuffer(("ldr_aa",), "aa_mask_depth"),
                        uniforms=self.uniforms(frame), mask=DepthMask("aa_mask_depth", "<", 0.5))
