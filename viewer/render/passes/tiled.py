"""Tiled deferred shading (Olsson and Assarsson 2011): a compute pass bins lights per 16 x 16
tile against the tile's depth bounds, then a screen pass shades each pixel from its tile's list.

`light_tiles` owns the tile buffers (`TileBins`) and hands them to the passes after it that read
them this frame (`frame.resources["tile_bins"]`). It also writes the per-tile light count that
the `tiles` view shows, and the light lists of the transparent pass, so it can run for those
with any lighting technique; it builds only the outputs that a running pass reads.
"""

from __future__ import annotations

import moderngl

from viewer.render.gpu.bindings import SamplerBinder
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import ADDITIVE, draw_fullscreen
from viewer.render.gpu.gpu_scene import set_uniforms
from viewer.render.passes import feature_split
from viewer.render.lighting.lighting_inputs import grow_buffer
from viewer.render.passes.punctual import PunctualLightingPass
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View

TILE = 16
TILE_CAPACITY = 1024  # lights one tile can list; the count view shows the true number
MAX_LIGHTS = 65536  # lights one frame can bin (bitmask in shared memory: 8 KiB)
DEFINES = {"TILE_CAPACITY": f"{TILE_CAPACITY}u", "MAX_LIGHTS": f"{MAX_LIGHTS}u"}


def tile_grid(size) -> tuple[int, int]:
    return -(-size[0] // TILE), -(-size[1] // TILE)


def list_bytes(size, opaque: bool, transparent: bool) -> int:
    """Bytes of the tile lists and counts that TileBins.upload allocates."""
    tx, ty = tile_grid(size)
    return tx * ty * 4 * (opaque * (2 * TILE_CAPACITY + 3) + transparent * (TILE_CAPACITY + 1))


class TileBins:
    """GPU buffers: the per-tile near/far lists and counts, and the transparent surfaces' lists
    and counts (the light records themselves are the lighting inputs' buffer, binding 0)."""

    BUFFERS = {"lists": 1, "counts": 2, "transparent_lists": 3, "transparent_counts": 4}  # name -> binding

    def __init__(self):
        for name in self.BUFFERS:
            setattr(self, name, None)
        self.tiles = (0, 0)
        self.light_count = 0

    def upload(self, frame, opaque: bool, transparent: bool) -> None:
        self.light_count = frame.lighting.bind_records(frame, MAX_LIGHTS)
        frame.stats["lights_dropped"] = max(0, len(frame.light_records) - MAX_LIGHTS)
        tx, ty = tile_grid(frame.size)
        ctx = frame.ctx
        if opaque:
            self.lists = grow_buffer(ctx, self.lists, 2 * tx * ty * TILE_CAPACITY * 4)  # near and far halves
            self.counts = grow_buffer(ctx, self.counts, 3 * tx * ty * 4)  # near count, far count, split depth
        if transparent:
            self.transparent_lists = grow_buffer(ctx, self.transparent_lists, tx * ty * TILE_CAPACITY * 4)
            self.transparent_counts = grow_buffer(ctx, self.transparent_counts, tx * ty * 4)
        self.tiles = (tx, ty)

    def bind(self, frame) -> None:
        frame.lighting.bind_records(frame, MAX_LIGHTS)
        for name, binding in self.BUFFERS.items():
            buf = getattr(self, name)
            if buf is not None:
                buf.bind_to_storage_buffer(binding)

    def release(self) -> None:
        for name in self.BUFFERS:
            buf = getattr(self, name)
            if buf is not None:
                buf.release()
            setattr(self, name, None)


@register_pass
class LightTilesPass(Pass):
    name = "light_tiles"
    summary = "bin the lights into 16 x 16 tiles (compute shader)"
    order = Stage.LIGHTING + 20
    views = (View("tiles", "lights per 16 x 16 tile, heat-mapped", "tile_count", "MODE_TILES"),)
    OUTPUTS = ("tile_lists", "tile_count", "transparent_lists")

    def __init__(self):
        self.bins = TileBins()

    def targets(self, settings, traits):
        return {"tile_count": TargetDesc(1, "f4", tile=TILE)}  # the lists are buffers (buffer_bytes)

    def io(self, settings):
        return ("vdepth",), self.OUTPUTS

    def optional_writes(self, settings):
        return self.OUTPUTS  # each is built only for a reader

    def buffer_bytes(self, settings, size, writes):
        return list_bytes(size, "tile_lists" in writes, "transparent_lists" in writes)

    def disabled(self, settings):
        return None if settings.lighting.punctual else "lighting.punctual = false"

    def not_needed(self, traits, settings):
        return "the scene has no point or spot lights" if traits.punctual_lights == 0 else None

    def release(self) -> None:
        self.bins.release()

    def execute(self, frame) -> None:
        opaque, image, transparent = (name in frame.live for name in self.OUTPUTS)
        self.bins.upload(frame, opaque, transparent)
        frame.resources["tile_bins"] = self.bins
        flags = {"OPAQUE_LISTS": opaque, "TRANSPARENT_LIST": transparent, "TILE_IMAGE": image}
        cs = frame.shaders.compute("light_tiles.comp", {**DEFINES, **{k: 1 for k, on in flags.items() if on}})
        binder = SamplerBinder(frame, cs).gbuffer()
        self.bins.bind(frame)
        if image:
            frame.pool.texture("tile_count").bind_to_image(0, read=False, write=True)
        set_uniforms(cs, frame.camera.uniforms())
        set_uniforms(cs, {"u_light_count": self.bins.light_count, "u_tiles_x": self.bins.tiles[0]})
        cs.run(*self.bins.tiles)  # one work group per tile
        frame.ctx.memory_barrier(moderngl.SHADER_STORAGE_BARRIER_BIT | moderngl.SHADER_IMAGE_ACCESS_BARRIER_BIT
                                 | moderngl.TEXTURE_FETCH_BARRIER_BIT)
        binder.restore()


@register_pass
class TiledShadingPass(PunctualLightingPass):
    name = "tiled_lighting"
    summary = "shade each pixel with its tile's lights, blended additively"
    order = Stage.LIGHTING + 30
    technique = "tiled"
    own_reads = ("tile_lists",)

    def execute(self, frame) -> None:
        bins = frame.resources["tile_bins"]

        def bind(binder):
            frame.lighting.bind(frame, binder, ao=frame.settings.ssao.direct)
            bins.bind(frame)

        split = feature_split.splits(frame)  # the stencil test needs the depth-stencil attached
        fbo = frame.pool.framebuffer(("hdr",), "depth" if split else None)
        for defines, stencil in feature_split.lighting_draws(frame, DEFINES | frame.lighting.defines(frame)):
            with feature_split.stencil_equal(stencil):
                draw_fullscreen(frame, "tiled_lighting.frag", defines=defines, fbo=fbo, blend=ADDITIVE,
                                uniforms={"u_tiles_x": bins.tiles[0]}, binder_hook=bind)
