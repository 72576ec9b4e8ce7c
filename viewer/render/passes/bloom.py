"""Glow: bright light and emission bleed into their surroundings (shaders/bloom.frag).

The bright pass and first downsample write `bloom_0` at half resolution, each further level
halves again, and the upsamples add every level back into the one above. The result, divided by
the number of levels so that the chain adds at most the bright pass's own energy, is added to
the HDR image times `bloom.intensity`.
"""

from __future__ import annotations

import moderngl

from viewer.render.brightness import peak_radiance
from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply, target_or

MAX_LEVELS = 10
LEVELS = tuple(f"bloom_{k}" for k in range(MAX_LEVELS))


class BloomPass(Pass):
    name = "bloom"
    summary = "bright pass, downsample and upsample chains, added to the HDR image"

    def io(self, settings):
        emissive = () if settings.lighting.technique == "forward" else ("emissive",)
        return ("hdr",) + emissive, ("hdr",) + LEVELS[: settings.bloom.levels]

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

    def execute(self, frame: FrameContext) -> None:
        b = frame.settings.bloom
        ctx = frame.ctx
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        levels = LEVELS[: b.levels]
        exposure = float(frame.settings.render.exposure)

        def run(program, source, target, scale=1.0, blend=False):
            tex = frame.pool.texture(target)
            frame.pool.framebuffer((target,)).use()
            src = frame.pool.texture(source)
            src.filter = (moderngl.LINEAR, moderngl.LINEAR)
            src.use(0)
            if blend:
                ctx.enable(moderngl.BLEND)
                ctx.blend_func = moderngl.ONE, moderngl.ONE
                ctx.blend_equation = moderngl.FUNC_ADD
            apply(program, {"u_source": 0, "u_texel": (1.0 / src.size[0], 1.0 / src.size[1]),
                            "u_target_size": tuple(float(v) for v in tex.size), "u_scale": float(scale)})
            frame.helpers.fullscreen(program)
            ctx.disable(moderngl.BLEND)

        pre = frame.shaders.program("fullscreen.vert", "bloom.frag", {"PREFILTER": 1})
        emissive = target_or(frame, "emissive")
        emissive.filter = (moderngl.LINEAR, moderngl.LINEAR)  # sampled where the HDR image is
        emissive.use(1)
        apply(pre, {"u_emissive": 1, "u_exposure": exposure, "u_threshold": float(b.threshold), "u_knee": float(b.knee)})
        run(pre, "hdr", levels[0])
        down = frame.shaders.program("fullscreen.vert", "bloom.frag", {"DOWNSAMPLE": 1})
        for k in range(1, len(levels)):
            run(down, levels[k - 1], levels[k])
        up = frame.shaders.program("fullscreen.vert", "bloom.frag", {"UPSAMPLE": 1})
        for k in range(len(levels) - 2, -1, -1):
            run(up, levels[k + 1], levels[k], blend=True)
        # Each level holds about the bright pass's mean; their sum over the levels is averaged.
        run(up, levels[0], "hdr", scale=b.intensity / (len(levels) * exposure), blend=True)
        for tex in [frame.pool.texture(n) for n in levels + ("hdr",)] + [emissive]:
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
