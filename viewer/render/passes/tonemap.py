"""HDR to display: exposure, tone mapping and sRGB encoding, last in the lit chain."""

from __future__ import annotations

from viewer.render.framegraph import Stage
from viewer.render.fullscreen import FullscreenPass
from viewer.render.registry import register_pass
from viewer.render.targets import TargetDesc

TONEMAPS = {"aces": 0, "reinhard": 1, "none": 2}


@register_pass
class TonemapPass(FullscreenPass):
    name = "tonemap"
    summary = "exposure, tone mapping and sRGB encoding"
    order = Stage.TONEMAP
    shader = "tonemap.frag"
    output = "ldr"

    def targets(self, settings, traits):
        return {"ldr": TargetDesc(4, "f1")}  # tone-mapped, sRGB-encoded

    def io(self, settings):
        return ("hdr",), ("ldr",)

    def publish(self, settings):
        return {"final": "ldr"}

    def inputs(self, frame):
        return {"u_hdr": "hdr"}

    def uniforms(self, frame):
        r = frame.settings.render
        return {"u_exposure": float(r.exposure), "u_tonemap": TONEMAPS[r.tonemap]}
