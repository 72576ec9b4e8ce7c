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


DISPLAY_COPY = "ldr_display"  # with linear_output at render scale 1: the encoded image too, for temporal AA


def display_copy(settings, traits) -> bool:
    """Whether the tone map also writes the encoded image beside the linear one: for temporal AA
    at render scale 1, whose picture it is where the resolve keeps the current sample."""
    return linear_output(settings, traits) and not traits.upscaled and settings.aa.taa_skip_contrast > 0.0


def linear_output(settings, traits) -> bool:
    """Whether the tone-mapped image is kept linear: for temporal AA (shaders/taa.frag), which
    runs where aa.mode = taa but for still frames being refined."""
    return settings.aa.mode == "taa" and traits is not None and not traits.refining


@register_pass
class TonemapPass(FullscreenPass):
    name = "tonemap"
    summary = "exposure, tone mapping and sRGB encoding, adding the glow where bloom runs"
    order = Stage.TONEMAP
    shader = "tonemap.frag"
    output = "ldr"

    def targets(self, settings, traits):
        # Tone-mapped, sRGB-encoded; for temporal AA, which resolves in linear light, the display
        # values before the encoding, in half floats: it would otherwise decode every tap it reads.
        if not linear_output(settings, traits):
            return {"ldr": TargetDesc(4, "f1")}
        return {"ldr": TargetDesc(4, "f2"), **({DISPLAY_COPY: TargetDesc(4, "f1")} if display_copy(settings, traits) else {})}

    def traits_io(self, traits, settings):
        return (), ((DISPLAY_COPY,) if display_copy(settings, traits) else ())

    def io(self, settings):
        return ("hdr", "@bloom"), ("ldr",)

    def publish(self, settings):
        return {"final": "ldr"}

    def defines(self, frame):
        return {"TONEMAP": TONEMAPS[frame.settings.render.tonemap], **({"BLOOM": 1} if frame.alias("bloom") else {}),
                **({"LINEAR_OUTPUT": 1} if linear_output(frame.settings, frame.plan.traits) else {}),
                **({"DISPLAY_COPY": 1} if display_copy(frame.settings, frame.plan.traits) else {})}

    def inputs(self, frame):
        glow = frame.alias("bloom")  # the bloom chain's top level, where bloom ran
        return {"u_hdr": "hdr", **({"u_bloom": linear(glow)} if glow else {})}

    def uniforms(self, frame):
        r = frame.settings.render
        glow = frame.alias("bloom")
        return {"u_exposure": float(r.exposure), **(composite_uniforms(frame, glow) if glow else {})}

    def outputs(self, frame):
        return (self.output, DISPLAY_COPY) if display_copy(frame.settings, frame.plan.traits) else (self.output,)
