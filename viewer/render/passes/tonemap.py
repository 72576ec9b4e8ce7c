"""HDR to display: the bloom composite (the chain's last upsample, fused here: one full-resolution
pass and its blend into the float32 HDR target fewer), exposure, tone mapping and sRGB encoding,
last in the lit chain."""

from __future__ import annotations

from viewer.render.gpu.bindings import linear
from viewer.render.graph.framegraph import Stage
from viewer.render.passes.bloom import composite_uniforms
from viewer.render.graph.fullscreen import FullscreenPass
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc

TONEMAPS = {"aces": 0, "reinhard": 1, "none": 2, "neutral": 3}


@register_pass
class TonemapPass(FullscreenPass):
    name = "tonemap"
    summary = "exposure, tone mapping and sRGB encoding, adding the glow where bloom runs"
    order = Stage.TONEMAP
    shader = "tonemap.frag"
    output = "ldr"

    def targets(self, settings, traits):
        return {"ldr": TargetDesc(4, "f1")}  # tone-mapped, sRGB-encoded

    def io(self, settings):
        return ("hdr", "@bloom"), ("ldr",)

    def publish(self, settings):
        return {"final": "ldr"}

    def defines(self, frame):
        return {"TONEMAP": TONEMAPS[frame.settings.render.tonemap], **({"BLOOM": 1} if frame.alias("bloom") else {})}

    def inputs(self, frame):
        glow = frame.alias("bloom")  # the bloom chain's top level, where bloom ran
        return {"u_hdr": "hdr", **({"u_bloom": linear(glow)} if glow else {})}

    def uniforms(self, frame):
        r = frame.settings.render
        glow = frame.alias("bloom")
        return {"u_exposure": float(r.exposure), **(composite_uniforms(frame, glow) if glow else {})}
