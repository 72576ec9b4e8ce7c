"""Motion blur on the linear HDR image, along the G-buffer's velocity target
(shaders/motion_blur.frag, after McGuire et al. 2012).

Why here in the chain: motion blur integrates the light that reaches the sensor while the
shutter is open, which is linear radiance, so it runs on the HDR image before bloom (a lens
effect on that light), tone mapping (the sensor and display response) and AA (which works on
displayed contrast). It writes `hdr_temp` and copies the result back to `hdr`, so that the
passes after it read the same target whether it ran or not.
"""

from __future__ import annotations

from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import draw_fullscreen
from viewer.render.passes.screen_lighting import HDR
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc

TILE = 16


@register_pass
class MotionBlurPass(Pass):
    name = "motion_blur"
    summary = "blur along each pixel's screen velocity"
    order = Stage.HDR_EFFECTS

    def targets(self, settings, traits):
        return {"hdr_temp": HDR,  # as hdr: motion blur copies back into it
                "mb_tiles": TargetDesc(2, "f2", tile=TILE), "mb_neighbor": TargetDesc(2, "f2", tile=TILE)}

    def io(self, settings):
        return ("hdr", "velocity", "vdepth"), ("hdr", "mb_tiles", "mb_neighbor", "hdr_temp")

    def disabled(self, settings):
        if not settings.motion_blur.enabled:
            return "motion_blur.enabled = false"
        t = settings.lighting.technique
        return "lighting.technique = forward has no velocity target" if t == "forward" else None

    def not_needed(self, traits, settings):
        # traits.animated is whether this frame's pose differs from the previous frame's (or the
        # shutter's start): an animated file drawn twice at one time has nothing to blur.
        return None if traits.moving else "nothing moved since the previous frame (no mesh and not the camera)"

    def execute(self, frame) -> None:
        s = frame.settings.motion_blur
        common = {"u_viewport": tuple(float(v) for v in frame.size), "u_max_length": float(s.max_length)}
        draw_fullscreen(frame, "motion_blur.frag", defines={"TILE_MAX": 1}, inputs={"u_velocity": "velocity"},
                        outputs=("mb_tiles",), uniforms=common)
        draw_fullscreen(frame, "motion_blur.frag", defines={"NEIGHBOR_MAX": 1}, inputs={"u_tiles": "mb_tiles"},
                        outputs=("mb_neighbor",), uniforms=common)
        draw_fullscreen(frame, "motion_blur.frag", defines={"GATHER": 1},
                        inputs={"u_color": "hdr", "u_velocity": "velocity", "u_neighbor": "mb_neighbor", "u_depth": "vdepth"},
                        outputs=("hdr_temp",), uniforms={**common, "u_samples": int(s.samples)})
        frame.ctx.copy_framebuffer(frame.pool.framebuffer(("hdr",)), frame.pool.framebuffer(("hdr_temp",)))
