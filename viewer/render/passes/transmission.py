"""The opaque frame, copied for the surfaces that look through it (KHR_materials_transmission).

After the opaque composite the lit HDR frame is copied into a mip chain (shaders/
transmission_copy.frag, then glGenerateMipmap's 2x2 box filter). The transparent pass draws the
transmissive surfaces, sorted with the alpha-blended ones, and each reads the copy along its
refracted view ray at a level chosen from its roughness and ior (the Khronos Sample Viewer's
approach; shaders/common/transmission.glsl). What the copy cannot hold, it cannot show: a
transmissive surface seen through another sees only the opaque frame, and refraction cannot see
what is off screen (the edge texels are repeated).

The copy is RGBA16F: half of RGBA32F's bytes for a picture that is only looked at through a
surface; the copy clamps to fp16's largest finite value, so that no Inf reaches a mip level."""

from __future__ import annotations

from time import perf_counter

import moderngl

from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import draw_fullscreen
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc

SOURCE = TargetDesc(4, "f2", mips=16)  # the whole chain, down to 1x1 (levels past it are not made)


@register_pass
class TransmissionSourcePass(Pass):
    name = "transmission_source"
    summary = "copy the lit opaque frame into a mip chain for the transmissive surfaces to look through"
    order = Stage.TRANSPARENCY - 1

    def __init__(self):
        self.sampler: moderngl.Sampler | None = None

    def targets(self, settings, traits):
        return {"transmission_source": SOURCE}

    def io(self, settings):
        return ("hdr",), ("transmission_source",)

    def why_runs(self, traits, settings):
        return "a transmissive surface is on screen: it looks through this copy of the opaque frame"

    def not_needed(self, traits, settings):
        return None if traits.transmissive else "no transmissive surface is on screen"

    def execute(self, frame) -> None:
        draw_fullscreen(frame, "transmission_copy.frag", inputs={"u_source": "hdr"}, outputs=("transmission_source",))
        fenced = frame.settings.profile.fence  # (bench transmission: the mips apart from the copy)
        if fenced:
            frame.ctx.finish()
        t0 = perf_counter()
        frame.pool.texture("transmission_source").build_mipmaps(0, SOURCE.mips - 1)
        if fenced:
            frame.ctx.finish()
            frame.stats["transmission_mips_ms"] = (perf_counter() - t0) * 1e3
        if self.sampler is None:  # trilinear across the chain, for this pass's readers only
            self.sampler = frame.ctx.sampler(filter=(moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR),
                                             repeat_x=False, repeat_y=False)
        frame.resources["transmission_sampler"] = self.sampler

    def release(self) -> None:
        if self.sampler is not None:
            self.sampler.release()
            self.sampler = None
