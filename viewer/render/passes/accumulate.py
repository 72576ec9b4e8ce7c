"""Still-frame refinement: while the camera, the scene and the settings stay as they were, each
frame is drawn with a new sub-pixel jitter (the renderer's `refine`) and this pass averages the
finished images in linear light, so that a still image converges towards a supersampled one (as
three.js's TAARenderPass with `accumulate`, or Blender's viewport). Any change starts over: the
renderer then asks for a new image (refine index 0), which this pass copies as it is.

It runs last among the image filters, on the finished picture (after antialiasing), and is the
finished picture from then on ("final")."""

from __future__ import annotations

from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import ADDITIVE, draw_fullscreen
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View


@register_pass
class AccumulatePass(Pass):
    name = "accumulate"
    summary = "average sub-pixel-jittered still frames in linear light"
    order = Stage.LDR_EFFECTS + 90
    views = (View("refined", "the still frame averaged over its jittered frames", "refined"),)

    def targets(self, settings, traits):
        # The sum survives from frame to frame: persistent.
        return {"refine_sum": TargetDesc(4, "f4", persistent=True), "refined": TargetDesc(4, "f1")}

    def io(self, settings):
        return ("@final",), ("refine_sum", "refined")

    def publish(self, settings):
        return {"final": "refined"}

    def disabled(self, settings):
        return None if settings.render.refine_frames > 0 else "render.refine_frames = 0"

    def not_needed(self, traits, settings):
        return None if traits.refining else "the frame is not a still frame being refined (render(refine=True))"

    def execute(self, frame) -> None:
        k = frame.refine_index
        if not frame.refine_complete:  # a complete sum takes no more frames: it would count one twice
            if k == 0:  # a new image
                frame.pool.framebuffer(("refine_sum",)).clear(0.0, 0.0, 0.0, 0.0)
            draw_fullscreen(frame, "accumulate.frag", defines={"ADD": 1}, inputs={"u_source": frame.alias("final")},
                            outputs=("refine_sum",), blend=ADDITIVE)
        draw_fullscreen(frame, "accumulate.frag", defines={"RESOLVE": 1}, inputs={"u_source": "refine_sum"},
                        outputs=("refined",), uniforms={"u_weight": 1.0 / (k + 1)})
