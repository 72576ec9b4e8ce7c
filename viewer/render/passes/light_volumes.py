"""Point and spot lights as light volumes, instanced: one draw call per volume shape.

Each volume's back faces are drawn (front faces culled) with the depth test inverted
(GEQUAL against the G-buffer depth) and depth clamping on. A back face passes where the
visible surface lies in front of it, which holds whether the camera is outside or inside the
volume, and depth clamping keeps back faces beyond the far plane (or volumes cut by the near
plane) from being clipped away. The shader then evaluates the exact windowed falloff, which
is zero outside the light's range, so the wasted pixels in front of the volume add nothing.
"""

from __future__ import annotations

from time import perf_counter

import moderngl
import numpy as np

from viewer.render.lighting import lights as light_data
from viewer.render.gpu.bindings import mesh_binder
from viewer.render.graph.framegraph import Stage
from viewer.render.gpu.gpu_scene import buffer_layout, set_uniforms
from viewer.render.passes import feature_split
from viewer.render.passes.punctual import PunctualLightingPass
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View
from viewer.scene import transforms

GL_DEPTH_CLAMP = 0x864F
INSTANCE_FORMAT = "4f 4f 4f 4f/i"
INSTANCE_ATTRIBUTES = ("in_pos_range", "in_color_type", "in_dir_scale", "in_spot_offset")


class VolumeMeshes:
    """The unit sphere and cone, and per-program VAOs that pair them with an instance buffer."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.shapes = {}
        for name, (v, f) in {"sphere": light_data.icosphere(1), "cone": light_data.cone(16)}.items():
            self.shapes[name] = (ctx.buffer(v.tobytes()), ctx.buffer(f.tobytes()), int(f.size))
        self.instances = {name: ctx.buffer(reserve=light_data.RECORD_FLOATS * 4 * 16) for name in self.shapes}
        self._vaos: dict[tuple, moderngl.VertexArray] = {}

    def draw(self, program: moderngl.Program, records: np.ndarray, stats: dict | None = None) -> int:
        """Upload and draw: sphere volumes where the cone tangent (column 14) is 0, else cones."""
        draws = 0
        t0 = perf_counter()
        for name, mask in (("sphere", records[:, 14] <= 0.0), ("cone", records[:, 14] > 0.0)):
            batch = np.ascontiguousarray(records[mask])
            if len(batch) == 0:
                continue
            buf = self.instances[name]
            if buf.size < batch.nbytes:
                buf.orphan(max(batch.nbytes, buf.size * 2))
                self._drop_vaos(name)
            buf.write(batch.tobytes())
            if stats is not None:
                stats["light_upload_ms"] = stats.get("light_upload_ms", 0.0) + (perf_counter() - t0) * 1e3
            self._vao(program, name).render(moderngl.TRIANGLES, vertices=self.shapes[name][2], instances=len(batch))
            draws += 1
            t0 = perf_counter()
        return draws

    def _vao(self, program, name) -> moderngl.VertexArray:
        key = (program.glo, name)
        if key not in self._vaos:
            vbo, ibo, _ = self.shapes[name]
            self._vaos[key] = self.ctx.vertex_array(
                program, [(vbo, "3f", "in_position"),
                          (self.instances[name], *buffer_layout(program, INSTANCE_FORMAT, INSTANCE_ATTRIBUTES))],
                index_buffer=ibo, index_element_size=4)
        return self._vaos[key]

    def _drop_vaos(self, name: str) -> None:
        for key in [k for k in self._vaos if k[1] == name]:
            self._vaos.pop(key).release()

    def release(self) -> None:
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()
        for vbo, ibo, _ in self.shapes.values():
            vbo.release()
            ibo.release()
        for b in self.instances.values():
            b.release()


def draw_volumes(frame, program: moderngl.Program, meshes: VolumeMeshes, fbo: moderngl.Framebuffer) -> int:
    """The raster state that makes volumes correct from inside and across near/far."""
    ctx = frame.ctx
    fbo.depth_mask = False
    fbo.use()
    ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
    ctx.depth_func = frame.camera.depth_behind
    ctx.cull_face = "front"
    ctx.front_face = "ccw"
    ctx.blend_func = moderngl.ONE, moderngl.ONE
    ctx.blend_equation = moderngl.FUNC_ADD
    ctx.enable_direct(GL_DEPTH_CLAMP)
    binder = mesh_binder(frame, program).gbuffer()
    try:
        frame.lighting.bind(frame, binder, ao=frame.settings.ssao.direct)
        set_uniforms(program, frame.camera.uniforms())
        set_uniforms(program, {"u_view_proj": transforms.gl_bytes(frame.camera.gl_view_proj_rel)})
        return meshes.draw(program, frame.light_records, frame.stats)
    finally:
        binder.restore()
        ctx.disable_direct(GL_DEPTH_CLAMP)
        fbo.depth_mask = True


@register_pass
class LightVolumePass(PunctualLightingPass):
    name = "light_volumes"
    summary = "point and spot lights as instanced volumes, blended additively"
    order = Stage.LIGHTING + 10
    technique = "volumes"
    own_reads = ("depth",)

    def __init__(self):
        self.meshes: VolumeMeshes | None = None

    def execute(self, frame) -> None:
        self.meshes = self.meshes or VolumeMeshes(frame.ctx)
        fbo = frame.pool.framebuffer(("hdr",), "depth")
        frame.stats["light_volume_draws"] = 0
        for defines, stencil in feature_split.lighting_draws(frame, frame.lighting.defines(frame)):
            program = frame.shaders.program("light_volume.vert", "light_volume.frag", defines)
            with feature_split.stencil_equal(stencil):
                frame.stats["light_volume_draws"] += draw_volumes(frame, program, self.meshes, fbo)
        frame.stats["lights_drawn"] = len(frame.light_records)

    def release(self) -> None:
        if self.meshes:
            self.meshes.release()
            self.meshes = None


@register_pass
class LightCountPass(LightVolumePass):
    """The same volumes with the same raster state, counting instead of shading."""

    name = "light_count"
    summary = "count the light volumes that touch each pixel"
    order = Stage.DEBUG
    views = (View("lights", "light volumes per pixel, heat-mapped up to debug.heat_max", "light_count", "MODE_LIGHTS",
                  overlay_slot=8),)

    def targets(self, settings, traits):
        return {"light_count": TargetDesc(1, "f2")}

    def io(self, settings):
        return ("vdepth", "depth"), ("light_count",)

    def disabled(self, settings):
        return None

    def execute(self, frame) -> None:
        self.meshes = self.meshes or VolumeMeshes(frame.ctx)
        program = frame.shaders.program("light_volume.vert", "light_volume.frag", {"COUNT_ONLY": 1})
        clear = frame.pool.framebuffer(("light_count",))
        clear.use()
        clear.clear(0.0, 0.0, 0.0, 0.0)
        draw_volumes(frame, program, self.meshes, frame.pool.framebuffer(("light_count",), "depth"))
