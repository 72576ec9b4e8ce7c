"""The forward renderer: every fragment shaded by every light in one pass.

It is the oracle for the deferred path (same material code, BRDF and light records) and the
classic baseline that deferred shading replaces.
"""

from __future__ import annotations

import moderngl

from viewer.render import gbuffer
from viewer.render.gpu.bindings import mesh_binder
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.gpu.gpu_scene import OPAQUE_MODES, set_uniforms
from viewer.render.passes.screen_lighting import HDR
from viewer.render.graph.registry import register_pass


def punctual_count(frame) -> int:
    """How many light records a forward-shaded fragment loops over (0: point and spot lights off)."""
    count = frame.lighting.bind_records(frame)
    return count if frame.settings.lighting.punctual else 0


@register_pass
class ForwardPass(Pass):
    name = "forward"
    summary = "shade every fragment with every light (lighting.technique = forward)"
    order = Stage.LIGHTING + 40

    def targets(self, settings, traits):
        return {"hdr": HDR, "depth": gbuffer.depth_desc(settings, traits)}

    def io(self, settings):
        return ("@environment", "@shadow_map"), ("hdr", "depth")

    def disabled(self, settings):
        t = settings.lighting.technique
        return None if t == "forward" else f"lighting.technique = {t}"

    def execute(self, frame) -> None:
        count = punctual_count(frame)
        defines = frame.lighting.defines(frame)
        fbo = frame.pool.framebuffer(("hdr",), "depth")
        fbo.depth_mask = True
        fbo.use()
        bg = frame.settings.render.background
        fbo.clear(float(bg[0]), float(bg[1]), float(bg[2]), 1.0, depth=frame.camera.depth_clear)
        ctx = frame.ctx
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = frame.camera.depth_nearer
        binders = []

        def prepare(program):
            binders.append(mesh_binder(frame, program))
            frame.lighting.bind(frame, binders[-1], ao=False)  # no G-buffer, so no AO
            set_uniforms(program, {"u_light_count": count})
            set_uniforms(program, frame.camera.uniforms())  # view_direction() of common/camera.glsl

        # Blended materials are composited afterwards by the transparent pass, as in the deferred path.
        frame.stats["forward_draws"] = frame.gpu.draw(lambda textures: frame.shaders.program("mesh.vert", "forward.frag", {**defines, **textures}),
                                                      frame.camera, frame.settings, frame.pose, OPAQUE_MODES, prepare=prepare)
        for binder in binders:
            binder.restore()
