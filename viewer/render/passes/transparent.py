"""Transparency, which classic deferred shading cannot do: alpha-BLEND materials are left out of
the G-buffer and drawn here, after the deferred composite, forward-shaded and composited `over`
the lit image (premultiplied alpha). Transmissive materials (KHR_materials_transmission) are
drawn here too, in the same order: opaque in alpha, they look through the copy of the opaque frame
that transmission_source made (passes/transmission.py).

* Order: instances back to front, and each small mesh's triangles too (viewer/render/blend_order.py).
* Depth: tested against the G-buffer depth, never written, so blended surfaces behind opaque ones
  are hidden and blended layers do not hide each other.
* Lights: the many-light technique's lists. `light_tiles` bins the lights for each tile from the
  near plane to the tile's farthest opaque depth (TRANSPARENT_LIST), and each fragment loops over
  its tile's list only. With lighting.technique = forward (the reference) it loops over all lights.
* AO does not apply (it is computed from the opaque G-buffer), nor do the G-buffer's edge mask
  and velocity: blended surfaces keep FXAA-style edges and no motion blur of their own.
"""

from __future__ import annotations

import moderngl

from viewer.render.gpu.bindings import Sampled, mesh_binder
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.gpu.gpu_scene import set_uniforms
from viewer.render.passes.forward import punctual_count
from viewer.render.passes.tiled import DEFINES
from viewer.render.graph.registry import register_pass

BLEND_OVER = (moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ZERO, moderngl.ONE)  # alpha kept


def uses_tile_lists(settings) -> bool:
    return settings.lighting.punctual and settings.lighting.technique != "forward"


@register_pass
class TransparentPass(Pass):
    name = "transparent"
    summary = "alpha-blended surfaces back to front, depth-tested, lit from the tile light lists"
    order = Stage.TRANSPARENCY

    def io(self, settings):
        lists = ("transparent_lists",) if uses_tile_lists(settings) else ()
        return ("hdr", "depth", "@environment", "@shadow_map") + lists, ("hdr",)

    def traits_io(self, traits, settings):
        return ("transmission_source",) if traits.transmissive else (), ()

    def not_needed(self, traits, settings):
        return None if traits.blended or traits.transmissive else "no material is alpha BLEND or transmissive"

    def execute(self, frame) -> None:
        settings = frame.settings
        ctx = frame.ctx
        if settings.lighting.technique == "forward":
            defines, extra = {"ALL_LIGHTS": 1}, {"u_light_count": punctual_count(frame)}
        elif "transparent_lists" in frame.live:  # light_tiles filled them this frame
            bins = frame.resources["tile_bins"]
            bins.bind(frame)
            defines, extra = {**DEFINES, "TILE_LISTS": 1}, {"u_tiles_x": bins.tiles[0]}
        else:  # no point or spot lights to list
            defines, extra = {}, {}
        defines = {**defines, **frame.lighting.defines(frame)}
        fbo = frame.pool.framebuffer(("hdr",), "depth")
        fbo.depth_mask = False
        fbo.use()
        ctx.enable(moderngl.DEPTH_TEST | moderngl.BLEND)
        ctx.depth_func = frame.camera.depth_nearer
        ctx.blend_func = BLEND_OVER
        ctx.blend_equation = moderngl.FUNC_ADD
        binders = []

        def prepare(program):
            binders.append(mesh_binder(frame, program))
            frame.lighting.bind(frame, binders[-1], ao=False)  # AO is of the opaque surfaces
            if frame.pool.has("transmission_source"):
                binders[-1].bind("u_transmission_source", Sampled("transmission_source",
                                                                  sampler=frame.resources["transmission_sampler"]))
                set_uniforms(program, {"u_transmission_width": float(frame.pool.texture("transmission_source").size[0])})
            set_uniforms(program, extra)
            set_uniforms(program, frame.camera.uniforms())  # view_direction() of common/camera.glsl

        try:
            frame.stats.update(frame.gpu.draw_blended(
                lambda textures: frame.shaders.program("mesh.vert", "transparent.frag", {**defines, **textures}),
                frame.camera, settings, frame.pose, prepare=prepare))
        finally:
            for binder in binders:
                binder.restore()
            fbo.depth_mask = True
