"""Glow: bright light and emission bleed into their surroundings (shaders/bloom.frag).

The bright pass and first downsample write `bloom_0` at half resolution, each further level
halves again, and the upsamples add every level back into the one above. The result, divided by
the number of levels so that the chain adds at most the bright pass's own energy, is added to
the HDR image times `bloom.intensity` by the tone map (passes/tonemap.py), which does the last
upsample as it reads the image: the `hdr` target itself holds the light before the glow.
"""

from __future__ import annotations

from viewer.render.gpu.bindings import linear
from viewer.render.lighting.brightness import peak_radiance
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import ADDITIVE, draw_fullscreen
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View

MAX_LEVELS = 10
LEVELS = tuple(f"bloom_{k}" for k in range(MAX_LEVELS))


@register_pass
class BloomPass(Pass):
    name = "bloom"
    summary = "bright pass, downsample and upsample chains to the glow's top level (bloom_0), which the tone map adds"
    order = Stage.HDR_EFFECTS + 10
    views = (View("bloom", "the glow added to the image (half resolution)", "bloom_0", "MODE_BLOOM"),)

    def targets(self, settings, traits):
        return {name: TargetDesc(4, "f2", scale=0.5 ** (k + 1)) for k, name in enumerate(LEVELS)}

    def io(self, settings):
        emissive = () if settings.lighting.technique == "forward" else ("emissive",)
        return ("hdr",) + emissive, LEVELS[: settings.bloom.levels]

    def publish(self, settings):
        return {"bloom": LEVELS[0]}  # the chain's top level, which the tone map adds to the image

    def disabled(self, settings):
        if not settings.bloom.enabled:
            return "bloom.enabled = false"
        return "bloom.intensity = 0" if settings.bloom.intensity <= 0 else None

    def not_needed(self, traits, settings):
        peak = peak_radiance(traits, settings)
        if peak is None:
            return None
        b = settings.bloom
        knee = max(b.threshold - b.knee, 0.0)
        bright = peak * settings.render.exposure
        if bright > knee:
            return None
        return (f"no emission, no point or spot light, and no pixel can be brighter than {bright:.3g} "
                f"(bound, after exposure), under the bright pass's knee at {knee:.3g}")

    def execute(self, frame) -> None:
        b = frame.settings.bloom
        levels = LEVELS[: b.levels]
        exposure = float(frame.settings.render.exposure)

        def run(variant, source, target, blend=None, inputs=None, uniforms=None):
            src = frame.pool.texture(source)
            draw_fullscreen(frame, "bloom.frag", defines={variant: 1}, inputs={"u_source": linear(source), **(inputs or {})},
                            outputs=(target,), blend=blend,
                            uniforms={"u_texel": (1.0 / src.size[0], 1.0 / src.size[1]),
                                      "u_target_size": tuple(float(v) for v in frame.pool.texture(target).size),
                                      **(uniforms or {})})

        # Emission is sampled where the HDR image is (bilinear), and always glows.
        run("PREFILTER", "hdr", levels[0], inputs={"u_emissive": linear("emissive")},
            uniforms={"u_exposure": exposure, "u_threshold": float(b.threshold), "u_knee": float(b.knee)})
        for k in range(1, len(levels)):
            run("DOWNSAMPLE", levels[k - 1], levels[k])
        for k in range(len(levels) - 2, -1, -1):
            run("UPSAMPLE", levels[k + 1], levels[k], blend=ADDITIVE)


def composite_uniforms(frame, level: str) -> dict:
    """What the tone map needs to add the glow of `level` (the chain's top) to the image. Each
    level holds about the bright pass's mean; their sum over the levels is averaged."""
    b = frame.settings.bloom
    w, h = frame.pool.texture(level).size
    return {"u_bloom_texel": (1.0 / w, 1.0 / h),
            "u_bloom_scale": float(b.intensity / (b.levels * float(frame.settings.render.exposure)))}
