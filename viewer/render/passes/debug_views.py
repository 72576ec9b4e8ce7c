"""Debug views of single targets, and the overlay that tiles all of them beside the final image."""

from __future__ import annotations

import moderngl
import numpy as np

from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply, bind_gbuffer, target_or
from viewer.render.passes.tonemap import TONEMAPS

# View name -> (shader mode, targets it reads).
DEBUG_VIEWS = {
    "albedo": ("MODE_ALBEDO", ("albedo", "vdepth")),
    "normal": ("MODE_NORMAL", ("normal", "vdepth")),
    "depth": ("MODE_DEPTH", ("vdepth",)),
    "position": ("MODE_POSITION", ("vdepth",)),
    "metallic": ("MODE_METALLIC", ("material", "vdepth")),
    "roughness": ("MODE_ROUGHNESS", ("material", "vdepth")),
    "emissive": ("MODE_EMISSIVE", ("emissive", "vdepth")),
    "lights": ("MODE_LIGHTS", ("light_count", "vdepth")),
    "tiles": ("MODE_TILES", ("tile_count", "vdepth")),
    "ao": ("MODE_AO", ("ao", "vdepth")),
    "ao_blurred": ("MODE_AO_BLURRED", ("ao_blurred", "vdepth")),
    "ao_reference": ("MODE_AO_REFERENCE", ("ao_reference", "vdepth")),
    "ao_error": ("MODE_AO_ERROR", ("ao_reference", "vdepth")),  # + the AO lighting uses, see io()
    "bloom": ("MODE_BLOOM", ("bloom_0", "vdepth")),
    "aa_mask": ("MODE_AA_MASK", ("aa_edges", "vdepth")),
    "velocity": ("MODE_VELOCITY", ("velocity", "vdepth")),
}
MODES = ["MODE_FINAL"] + [m for m, _ in DEBUG_VIEWS.values()]
MODE_DEFINES = {m: i for i, m in enumerate(MODES)}
OVERLAY_TILES = ["final", "albedo", "normal", "depth", "position", "metallic", "roughness", "emissive", "lights",
                 "ao_blurred"]  # final top-left, then every G-buffer target, light count and AO


def _draw_tile(frame: FrameContext, program, mode: str, tile: tuple[int, int, int, int]) -> None:
    x, y, w, h = tile
    frame.ctx.viewport = tile
    apply(program, {"u_mode": MODE_DEFINES[mode], "u_tile": (x, y, w, h)})
    frame.helpers.fullscreen(program)


def _prepare(frame: FrameContext, fbo) -> moderngl.Program:
    program = frame.shaders.program("fullscreen.vert", "debug_view.frag", MODE_DEFINES)
    fbo.use()
    frame.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
    bind_gbuffer(frame, program)
    from viewer.render.passes.ssao import ao_output

    from viewer.render.passes.antialias import aa_output

    target_or(frame, aa_output(frame.settings) if frame.pool.has(aa_output(frame.settings)) else "ldr").use(0)
    target_or(frame, "light_count").use(1)
    target_or(frame, "tile_count").use(6)
    bloom = target_or(frame, "bloom_0")
    bloom.filter = (moderngl.LINEAR, moderngl.LINEAR)
    bloom.use(7)
    target_or(frame, "aa_edges").use(16)  # 8..14 hold the G-buffer
    for unit, name in ((2, "ao"), (3, "ao_blurred"), (4, "ao_reference"), (5, ao_output(frame.settings))):
        tex = target_or(frame, name, "white")
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        tex.use(unit)
    lo, hi = frame.scene.bounds()
    size = np.maximum(hi - lo, 1e-30)
    r = frame.settings.render
    apply(program, frame.camera.uniforms(), {
        "u_final": 0, "u_count": 1, "u_tiles": 6, "u_bloom": 7, "u_edges": 16,
        "u_max_length": float(frame.settings.motion_blur.max_length), "u_ao_raw": 2, "u_ao_blurred": 3, "u_ao_reference": 4, "u_ao_used": 5,
        "u_error_range": float(frame.settings.debug.error_range), "u_src_size": frame.size,
        "u_bounds_min": tuple(lo - frame.camera.position), "u_bounds_size": tuple(size),
        "u_exposure": float(r.exposure), "u_tonemap": TONEMAPS[r.tonemap], "u_heat_max": float(frame.settings.debug.heat_max),
    })
    return program


class DebugViewPass(Pass):
    name = "debug_view"
    summary = "show one target as colours"

    def io(self, settings):
        from viewer.render.passes.ssao import ao_output

        view = settings.render.view
        if view not in DEBUG_VIEWS:
            return (), ()
        reads = DEBUG_VIEWS[view][1] + ((ao_output(settings),) if view == "ao_error" else ())
        return reads, ("debug",)

    def execute(self, frame: FrameContext) -> None:
        fbo = frame.pool.framebuffer(("debug",))
        program = _prepare(frame, fbo)
        w, h = frame.size
        _draw_tile(frame, program, DEBUG_VIEWS[frame.settings.render.view][0], (0, 0, w, h))


class GBufferOverlayPass(Pass):
    name = "gbuffer_overlay"
    summary = "every target as a tile beside the final image"

    def io(self, settings):
        if settings.render.view != "gbuffer":
            return (), ()
        from viewer.render.passes.antialias import aa_output

        reads = {aa_output(settings)} | {t for v in OVERLAY_TILES[1:] for t in DEBUG_VIEWS[v][1]}
        return tuple(sorted(reads)), ("overlay",)

    def execute(self, frame: FrameContext) -> None:
        fbo = frame.pool.framebuffer(("overlay",))
        program = _prepare(frame, fbo)
        fbo.clear(0.0, 0.0, 0.0, 1.0)
        w, h = frame.size
        cols = 4
        rows = -(-len(OVERLAY_TILES) // cols)
        tw, th = max(w // cols, 1), max(h // rows, 1)
        for i, view in enumerate(OVERLAY_TILES):
            col, row = i % cols, i // cols
            mode = "MODE_FINAL" if view == "final" else DEBUG_VIEWS[view][0]
            # Row 0 of the grid is the top of the image, which is the top of the GL viewport.
            _draw_tile(frame, program, mode, (col * tw, h - (row + 1) * th, tw, th))
        frame.ctx.viewport = (0, 0, w, h)
