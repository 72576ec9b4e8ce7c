"""The last pass: the frame's picture at the output size (shaders/present.frag).

The scene is rendered at the render size; the output is what the caller asked for (the window's
framebuffer, the PNG). Where the two differ (dynamic resolution), this pass resamples the view's
target to the output size; where they are the same, it has nothing to do and the view's target
is the output."""

from __future__ import annotations

from viewer.render.gpu.bindings import linear
from viewer.render.graph.framegraph import OUTPUT, Stage
from viewer.render.graph.fullscreen import FullscreenPass, draw_fullscreen
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import OUTPUT_SIZE, TargetDesc


@register_pass
class PresentPass(FullscreenPass):
    name = "present"
    summary = "resample the view's picture to the output size"
    order = Stage.PRESENT
    shader = "present.frag"
    output = OUTPUT

    def targets(self, settings, traits):
        return {OUTPUT: TargetDesc(4, "f1", relative_to=OUTPUT_SIZE)}

    def io(self, settings):
        return ("@view",), (OUTPUT,)

    def publish(self, settings):
        return {OUTPUT: OUTPUT}

    def not_needed(self, traits, settings):
        return None if traits.upscaled else "the render size is the output size"

    def inputs(self, frame):
        return {"u_source": linear(frame.alias("view"))}

    def uniforms(self, frame):
        w, h = frame.output_size
        return {"u_output_size": (float(w), float(h))}

    def execute(self, frame) -> None:
        if frame.present_into is None:
            return super().execute(frame)
        w, h = frame.output_size  # straight into the caller's framebuffer (a window's)
        draw_fullscreen(frame, self.shader, inputs=self.inputs(frame), fbo=frame.present_into, viewport=(0, 0, w, h),
                        uniforms=self.uniforms(frame))
