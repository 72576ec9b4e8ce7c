"""Debug views of single targets, and the overlay that tiles them beside the final image.

Which views exist, what each shows and how, is declared by the passes that make the targets
(`Pass.views`, gathered by viewer/render/graph/views.py); this module only draws them with
shaders/debug_view.frag."""

from __future__ import annotations

import numpy as np

from viewer.render.gpu.bindings import Sampled
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import draw_fullscreen
from viewer.render.legend import overlay_tiles
from viewer.render.passes.tonemap import TONEMAPS
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View, find_view, overlay_views

# Display mode -> (bilinear sampling, stand-in where the target was not made). Modes that sample
# with texture() read sources at another resolution (half-resolution AO, the bloom chain).
MODES = {
    "MODE_COLOR": (False, "black"), "MODE_ALBEDO": (False, "black"), "MODE_NORMAL": (False, "black"),
    "MODE_DEPTH": (False, "black"), "MODE_POSITION": (False, "black"), "MODE_METALLIC": (False, "black"),
    "MODE_ROUGHNESS": (False, "black"), "MODE_EMISSIVE": (False, "black"), "MODE_LIGHTS": (False, "black"),
    "MODE_BLOOM": (True, "black"), "MODE_AA_MASK": (False, "black"), "MODE_VELOCITY": (False, "black"),
    "MODE_TILES": (False, "black"), "MODE_GREY": (True, "white"), "MODE_AO_ERROR": (True, "white"),
    "MODE_LAYER_DEPTH": (False, "black"),
}
MODE_DEFINES = {m: i for i, m in enumerate(MODES)}


def _dedupe(names) -> tuple[str, ...]:
    out = []
    for n in names:
        if n not in out:
            out.append(n)
    return tuple(out)


def view_reads(view: View) -> tuple[str, ...]:
    """What drawing a view reads: its source, the depth that masks the background, its extras."""
    return _dedupe((view.source, "vdepth") + view.extra)


def _inputs(frame, view: View) -> dict:
    linear, fallback = MODES[view.mode]
    names = [frame.alias(n[1:]) if n.startswith("@") else n for n in (view.source,) + view.extra]
    return {"u_source": Sampled(names[0], linear, fallback),
            "u_source2": Sampled(names[1] if len(names) > 1 else None, linear, fallback)}


def _uniforms(frame) -> dict:
    lo, hi = frame.scene.bounds()
    size = np.maximum(hi - lo, 1e-30)
    s = frame.settings
    return {"u_max_length": float(s.motion_blur.max_length), "u_error_range": float(s.debug.error_range),
            "u_src_size": frame.size, "u_bounds_min": tuple(lo - frame.camera.position), "u_bounds_size": tuple(size),
            "u_exposure": float(s.render.exposure), "u_tonemap": TONEMAPS[s.render.tonemap],
            "u_heat_max": float(s.debug.heat_max)}


def _draw_tile(frame, fbo, view: View, tile: tuple[int, int, int, int], uniforms: dict) -> None:
    draw_fullscreen(frame, "debug_view.frag", defines=MODE_DEFINES, inputs=_inputs(frame, view), fbo=fbo, viewport=tile,
                    uniforms={**uniforms, "u_mode": MODE_DEFINES[view.mode], "u_tile": tile})


@register_pass
class DebugViewPass(Pass):
    name = "debug_view"
    summary = "show one target as colours"
    order = Stage.DEBUG + 10

    def targets(self, settings, traits):
        return {"debug": TargetDesc(4, "f1")}

    def io(self, settings):
        view = find_view(settings.render.view)
        if view.output != "debug":
            return (), ()
        return view_reads(view), ("debug",)

    def execute(self, frame) -> None:
        w, h = frame.size
        _draw_tile(frame, frame.pool.framebuffer(("debug",)), find_view(frame.settings.render.view), (0, 0, w, h),
                   _uniforms(frame))


@register_pass
class GBufferOverlayPass(Pass):
    name = "gbuffer_overlay"
    summary = "every target as a tile beside the final image"
    order = Stage.DEBUG + 20
    views = (View("gbuffer", "every G-buffer target as a tile beside the final image", "@final", output="overlay"),)

    def targets(self, settings, traits):
        return {"overlay": TargetDesc(4, "f1")}

    def io(self, settings):
        if settings.render.view != "gbuffer":
            return (), ()
        return _dedupe(t for v in overlay_views() for t in view_reads(v)), ("overlay",)

    def execute(self, frame) -> None:
        fbo = frame.pool.framebuffer(("overlay",))
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 1.0)
        w, h = frame.size
        views = overlay_views()
        uniforms = _uniforms(frame)
        for view, (x, y, tw, th) in zip(views, overlay_tiles((w, h), len(views))):
            # The layout's row 0 is the top of the image; GL's viewport y runs up from the bottom.
            _draw_tile(frame, fbo, view, (x, h - y - th, tw, th), uniforms)
