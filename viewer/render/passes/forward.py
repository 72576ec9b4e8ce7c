"""The forward renderer: every fragment shaded by every light in one pass.

It is the oracle for the deferred path (same material code, BRDF and light records) and the
classic baseline that deferred shading replaces.
"""

from __future__ import annotations

import moderngl

from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply, light_uniforms, upload_records
from viewer.render.passes.geometry import OPAQUE_MODES


class ForwardPass(Pass):
    name = "forward"
    summary = "shade every fragment with every light (lighting.technique = forward)"

    def __init__(self):
        self.ssbo: moderngl.Buffer | None = None

    def io(self, settings):
        return (), ("hdr", "depth")

    def disabled(self, settings):
        t = settings.lighting.technique
        return None if t == "forward" else f"lighting.technique = {t}"

    def execute(self, frame: FrameContext) -> None:
        program = frame.shaders.program("mesh.vert", "forward.frag")
        records = frame.light_records if frame.settings.lighting.punctual else frame.light_records[:0]
        self.ssbo = upload_records(frame.ctx, self.ssbo, records)
        self.ssbo.bind_to_storage_buffer(0)
        fbo = frame.pool.framebuffer(("hdr",), "depth")
        fbo.depth_mask = True
        fbo.use()
        bg = frame.settings.render.background
        fbo.clear(float(bg[0]), float(bg[1]), float(bg[2]), 1.0, depth=frame.camera.depth_clear)
        ctx = frame.ctx
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = frame.camera.depth_nearer
        apply(program, light_uniforms(frame), {"u_light_count": len(records)})
        # Blended materials are composited afterwards by the transparent pass, as in the deferred path.
        frame.stats["forward_draws"] = frame.gpu.draw(program, frame.camera, frame.settings, frame.matrices, OPAQUE_MODES)
        ctx.disable(moderngl.CULL_FACE | moderngl.DEPTH_TEST)

    def release(self) -> None:
        if self.ssbo is not None:
            self.ssbo.release()
            self.ssbo = None
