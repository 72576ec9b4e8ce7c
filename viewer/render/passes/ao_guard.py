"""A guard band for AO (ssao.guard_band; issue 16): depth of the scene over the frame's pixel grid
extended by a margin on every side, so that AO finds occluders just off screen.

The band is (1 + 2 f) times the frame in each axis (f = ssao.guard_band), margins m = (band - frame)
/ 2. The projection's x and y rows are scaled by frame / band size: a band pixel centre at b is the
frame's ray through b - m, so AO reads the band with that offset and rebuilds positions with the
frame's own camera, also beyond the screen's edge
(shaders/ssao_gtao.frag, GUARD_BAND). Only depth is drawn; AO takes normals at its own pixel only.
"""

from __future__ import annotations

import copy

import moderngl
import numpy as np

from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc


@register_pass
class AOGuardPass(Pass):
    name = "ao_guard"
    summary = "depth over the frame's pixels plus a margin, for AO to see just off screen"
    order = Stage.GEOMETRY + 65

    def targets(self, settings, traits):
        return {"vdepth_guard": TargetDesc(1, "f4", scale=1.0 + 2.0 * float(settings.ssao.guard_band)),
                "depth_guard": TargetDesc(1, "f4", depth=True, scale=1.0 + 2.0 * float(settings.ssao.guard_band))}

    def io(self, settings):
        return (), ("vdepth_guard", "depth_guard")

    def disabled(self, settings):
        if not settings.ssao.enabled:
            return "ssao.enabled = false"
        if settings.ssao.guard_band <= 0.0:
            return "ssao.guard_band = 0"
        if settings.ssao.method != "gtao":
            return f"ssao.method = {settings.ssao.method}: only GTAO reads the guard band"
        return None

    def not_needed(self, traits, settings):
        if traits.triangles == 0:
            return "the scene has no triangles"
        if traits.scene_on_screen:
            # GTAO reads the band only off screen, where it would hold nothing but sky.
            return "the whole scene is on screen: nothing lies in the band beyond its edges"
        return None

    def why_runs(self, traits, settings):
        return (f"ssao.guard_band = {settings.ssao.guard_band:g}: GTAO finds occluders up to that fraction of the frame "
                "beyond its edges (one more depth pass, over the larger area)")

    def execute(self, frame) -> None:
        cam = frame.camera
        w, h = frame.size
        target = frame.pool.texture("vdepth_guard")
        gw, gh = target.size
        sx, sy = w / gw, h / gh
        band = copy.copy(cam)
        scale = np.diag([sx, sy, 1.0, 1.0])
        band.view_proj_rel = scale @ cam.view_proj_rel
        band.gl_view_proj_rel = scale @ cam.gl_view_proj_rel
        fbo = frame.pool.framebuffer(("vdepth_guard",), "depth_guard")
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=cam.depth_clear)
        ctx = frame.ctx
        ctx.viewport = (0, 0, gw, gh)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = cam.depth_nearer
        frame.stats["ao_guard_draws"] = frame.gpu.draw_positions("ao_guard.frag", band, frame.settings, frame.pose,
                                                                 prepare=lambda p: _forward(p, cam))
        ctx.viewport = (0, 0, w, h)
        frame.resources["ao_guard"] = ((gw - w) / 2.0, (gh - h) / 2.0)  # the margins, maybe half a pixel


def _forward(program, cam) -> None:
    program["u_cam_forward"].value = tuple(float(v) for v in cam.forward)
