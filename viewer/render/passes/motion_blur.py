"""Motion blur on the linear HDR image, along the G-buffer's velocity target
(shaders/motion_blur.frag, after McGuire et al. 2012).

Why here in the chain: motion blur integrates the light that reaches the sensor while the
shutter is open, which is linear radiance, so it runs on the HDR image before bloom (a lens
effect on that light), tone mapping (the sensor and display response) and AA (which works on
displayed contrast). It writes `hdr_temp` and copies the result back to `hdr`, so that the
passes after it read the same target whether it ran or not.
"""

from __future__ import annotations

import moderngl

from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply


class MotionBlurPass(Pass):
    name = "motion_blur"
    summary = "blur along each pixel's screen velocity"

    def io(self, settings):
        return ("hdr", "velocity", "vdepth"), ("hdr", "mb_tiles", "mb_neighbor", "hdr_temp")

    def disabled(self, settings):
        if not settings.motion_blur.enabled:
            return "motion_blur.enabled = false"
        t = settings.lighting.technique
        return "lighting.technique = forward has no velocity target" if t == "forward" else None

    def not_needed(self, traits, settings):
        return None if traits.moving else "no mesh is animated and the camera did not move"

    def execute(self, frame: FrameContext) -> None:
        s = frame.settings.motion_blur
        ctx = frame.ctx
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        common = {"u_viewport": tuple(float(v) for v in frame.size), "u_max_length": float(s.max_length)}
        tile = frame.shaders.program("fullscreen.vert", "motion_blur.frag", {"TILE_MAX": 1})
        frame.pool.framebuffer(("mb_tiles",)).use()
        frame.pool.texture("velocity").use(0)
        apply(tile, common, {"u_velocity": 0})
        frame.helpers.fullscreen(tile)
        near = frame.shaders.program("fullscreen.vert", "motion_blur.frag", {"NEIGHBOR_MAX": 1})
        frame.pool.framebuffer(("mb_neighbor",)).use()
        frame.pool.texture("mb_tiles").use(0)
        apply(near, common, {"u_tiles": 0})
        frame.helpers.fullscreen(near)
        gather = frame.shaders.program("fullscreen.vert", "motion_blur.frag", {"GATHER": 1})
        frame.pool.framebuffer(("hdr_temp",)).use()
        for unit, name in enumerate(("hdr", "velocity", "mb_neighbor", "vdepth")):
            frame.pool.texture(name).use(unit)
        apply(gather, common, {"u_color": 0, "u_velocity": 1, "u_neighbor": 2, "u_depth": 3, "u_samples": int(s.samples)})
        frame.helpers.fullscreen(gather)
        ctx.copy_framebuffer(frame.pool.framebuffer(("hdr",)), frame.pool.framebuffer(("hdr_temp",)))
