"""A second depth layer for AO (ssao.layers = 2; issue 16): the nearest surface behind the
G-buffer's at each pixel, at least a fraction of R behind it (shaders/second_layer.frag).

Screen-space AO sees one surface per pixel, so an occluder hidden behind a nearer surface is never
found: inside a room seen through a door, the room's walls beside the opening hide behind the
wall around it. With this layer GTAO marches both (shaders/ssao_gtao.frag, SECOND_LAYER): a sample
of either layer that rises above the horizon occludes, as in Mara et al.'s deep G-buffer AO (2016).
The cost is one more depth pass over the opaque meshes (alpha-masked ones count as opaque here).
"""

from __future__ import annotations

import moderngl

from viewer.render.lighting.ao_params import ssao_radius
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View

SEPARATION = 0.1  # of R: what lies closer behind the first surface is its own thickness


@register_pass
class SecondLayerPass(Pass):
    name = "second_layer"
    summary = "the nearest surface behind the G-buffer's, for AO to march as well"
    order = Stage.GEOMETRY + 60
    views = (View("depth2", "the second depth layer that AO marches (ssao.layers = 2): its depth, black where none",
                  "vdepth2", "MODE_LAYER_DEPTH"),)

    def targets(self, settings, traits):
        return {"vdepth2": TargetDesc(1, "f4"), "depth2": TargetDesc(1, "f4", depth=True)}

    def io(self, settings):
        return ("vdepth",), ("vdepth2", "depth2")

    def disabled(self, settings):
        if not settings.ssao.enabled:
            return "ssao.enabled = false"
        if settings.ssao.layers < 2:
            return "ssao.layers = 1"
        if settings.ssao.method != "gtao":
            return f"ssao.method = {settings.ssao.method}: only GTAO marches a second layer"
        return None

    def not_needed(self, traits, settings):
        return "the scene has no triangles" if traits.triangles == 0 else None

    def execute(self, frame) -> None:
        cam = frame.camera
        fbo = frame.pool.framebuffer(("vdepth2",), "depth2")
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=cam.depth_clear)
        ctx = frame.ctx
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = cam.depth_nearer
        first = frame.pool.texture("vdepth")
        separation = SEPARATION * ssao_radius(frame.scene, frame.settings)

        def prepare(program):
            first.use(7)
            program["u_first"].value = 7
            program["u_cam_forward"].value = tuple(float(v) for v in cam.forward)
            program["u_separation"].value = float(separation)

        frame.stats["second_layer_draws"] = frame.gpu.draw_positions("second_layer.frag", cam, frame.settings, frame.pose,
                                                                     prepare=prepare)
