"""Tiled deferred shading (Olsson and Assarsson 2011): a compute pass bins lights per 16 x 16
tile against the tile's depth bounds, then a screen pass shades each pixel from its tile's list.

The two passes share the light and tile buffers (`TileBins`). `light_tiles` also writes the
per-tile light count that the `tiles` debug view shows, and the light lists of the transparent
pass, so it can run for those with any lighting technique; it builds only the outputs that a
running pass reads.
"""

from __future__ import annotations

import moderngl

from viewer.render.framegraph import Pass
from viewer.render.passes.base import FrameContext, apply, bind_ao, bind_gbuffer, grow_buffer, light_uniforms, upload_records
from viewer.render.passes.punctual import PunctualLightingPass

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
    """GPU buffers: the frame's light records, the per-tile near/far lists and counts, and the
    transparent surfaces' lists and counts."""

    BUFFERS = ("lights", "lists", "counts", "transparent_lists", "transparent_counts")

    def __init__(self):
        for name in self.BUFFERS:
            setattr(self, name, None)
        self.tiles = (0, 0)
        self.light_count = 0

    def upload(self, frame: FrameContext, opaque: bool, transparent: bool) -> None:
        records = frame.light_records[:MAX_LIGHTS]
        frame.stats["lights_dropped"] = max(0, len(frame.light_records) - MAX_LIGHTS)
        tx, ty = tile_grid(frame.size)
        ctx = frame.ctx
        self.lights = upload_records(ctx, self.lights, records)
        if opaque:
            self.lists = grow_buffer(ctx, self.lists, 2 * tx * ty * TILE_CAPACITY * 4)  # near and far halves
            self.counts = grow_buffer(ctx, self.counts, 3 * tx * ty * 4)  # near count, far count, split depth
        if transparent:
            self.transparent_lists = grow_buffer(ctx, self.transparent_lists, tx * ty * TILE_CAPACITY * 4)
            self.transparent_counts = grow_buffer(ctx, self.transparent_counts, tx * ty * 4)
        self.tiles = (tx, ty)
        self.light_count = len(records)

    def bind(self) -> None:
        for binding, name in enumerate(self.BUFFERS):
            buf = getattr(self, name)
            if buf is not None:
                buf.bind_to_storage_buffer(binding)

    def release(self) -> None:
        for name in self.BUFFERS:  # shared: the second release finds None
            buf = getattr(self, name)
            if buf is not None:
                buf.release()
            setattr(self, name, None)


class LightTilesPass(Pass):
    name = "light_tiles"
    summary = "bin the lights into 16 x 16 tiles (compute shader)"

    def __init__(self, bins: TileBins):
        self.bins = bins

    OUTPUTS = ("tile_lists", "tile_count", "transparent_lists")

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

    def execute(self, frame: FrameContext) -> None:
        opaque, image, transparent = (name in frame.live for name in self.OUTPUTS)
        self.bins.upload(frame, opaque, transparent)
        flags = {"OPAQUE_LISTS": opaque, "TRANSPARENT_LIST": transparent, "TILE_IMAGE": image}
        cs = frame.shaders.compute("light_tiles.comp", {**DEFINES, **{k: 1 for k, on in flags.items() if on}})
        bind_gbuffer(frame, cs)
        self.bins.bind()
        if image:
            frame.pool.texture("tile_count").bind_to_image(0, read=False, write=True)
        apply(cs, frame.camera.uniforms(), {"u_light_count": self.bins.light_count, "u_tiles_x": self.bins.tiles[0]})
        cs.run(*self.bins.tiles)  # one work group per tile
        frame.ctx.memory_barrier(moderngl.SHADER_STORAGE_BARRIER_BIT | moderngl.SHADER_IMAGE_ACCESS_BARRIER_BIT
                                 | moderngl.TEXTURE_FETCH_BARRIER_BIT)


class TiledShadingPass(PunctualLightingPass):
    name = "tiled_lighting"
    summary = "shade each pixel with its tile's lights, blended additively"

    technique = "tiled"
    own_reads = ("tile_lists",)

    def __init__(self, bins: TileBins):
        self.bins = bins

    def execute(self, frame: FrameContext) -> None:
        program = frame.shaders.program("fullscreen.vert", "tiled_lighting.frag", DEFINES)
        fbo = frame.pool.framebuffer(("hdr",))
        fbo.use()
        ctx = frame.ctx
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.ONE, moderngl.ONE
        ctx.blend_equation = moderngl.FUNC_ADD
        bind_gbuffer(frame, program)
        bind_ao(frame, program, frame.settings.ssao.direct)
        self.bins.bind()
        apply(program, frame.camera.uniforms(), light_uniforms(frame), {"u_tiles_x": self.bins.tiles[0]})
        frame.helpers.fullscreen(program)
        ctx.disable(moderngl.BLEND)
