"""Baked AO on screen (ssao.baked): the lightmap of viewer/scene/baked_ao.py where the G-buffer
shows a still mesh, combined with screen-space AO where that runs (the smaller of the two).

The scene is baked on the first frame that needs it (load time; cached on disk after), and the
still meshes are drawn once more with their lightmap coordinates (shaders/baked_ao.vert/.frag).
A fragment writes only where its view depth is the G-buffer's (a depth-state match between two
programs is not guaranteed; a relative tolerance of 1e-3 is). The pass publishes "ao", so the
lighting passes read it. On a still scene screen-space AO does not run at all (its plan reason
says so); an animated scene is not baked, and this pass is not needed there.
"""

from __future__ import annotations

import moderngl
import numpy as np

from viewer.render.lighting.ao_params import ssao_radius
from viewer.render.gpu.bindings import Sampled
from viewer.render.graph.framegraph import Pass, Stage
from viewer.render.graph.fullscreen import draw_fullscreen
from viewer.render.graph.registry import register_pass
from viewer.render.graph.targets import TargetDesc
from viewer.render.graph.views import View
from viewer.scene import transforms
from viewer.scene.baked_ao import SAMPLES




@register_pass
class BakedAOPass(Pass):
    name = "baked_ao"
    summary = "AO ray-traced once into a lightmap, drawn where the G-buffer shows still meshes"
    order = Stage.AO + 18
    views = (View("ao_baked", "the AO lighting uses with ssao.baked: the lightmap, and screen-space AO where that ran",
                  "ao_baked", "MODE_GREY"),)

    def __init__(self):
        self._key = None
        self._baked = None
        self._lightmap: moderngl.Texture | None = None
        self._buffers: list = []  # per instance: (vbo, ibo)
        self._vaos: dict = {}

    def targets(self, settings, traits):
        return {"ao_baked": TargetDesc(1, "f2")}

    def io(self, settings):
        return ("@ao", "vdepth"), ("ao_baked",)

    def publish(self, settings):
        return {"ao": "ao_baked"}

    def disabled(self, settings):
        if not settings.ssao.enabled:
            return "ssao.enabled = false"
        if not settings.ssao.baked:
            return "ssao.baked = false"
        if settings.lighting.technique == "forward":
            return "lighting.technique = forward has no G-buffer to match"
        return None

    def not_needed(self, traits, settings):
        if settings.ssao.intensity <= 0.0:
            return "ssao.intensity = 0"
        if traits.triangles == 0:
            return "the scene has no triangles"
        if not traits.bakeable:
            return ("meshes of the scene move or deform: only a still scene is baked (screen-space AO covers it)"
                    if traits.can_animate else "skinned or morphed meshes are not baked (screen-space AO covers them)")
        return None

    def why_runs(self, traits, settings):
        return (f"ssao.baked: {SAMPLES} rays per lightmap texel, baked once per scene (cached on disk), "
                "drawn over the still meshes every frame")

    # ---- GPU resources ------------------------------------------------------------------------
    def release(self) -> None:
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()
        for vbo, ibo in self._buffers:
            vbo.release()
            ibo.release()
        self._buffers.clear()
        if self._lightmap is not None:
            self._lightmap.release()
            self._lightmap = None
        self._key = self._baked = None

    def _ensure(self, frame):
        """Bake (or read the cache) and upload, once per scene and radius."""
        from viewer.scene.baked_ao import bake

        scene = frame.scene
        radius = ssao_radius(scene, frame.settings)
        texels = float(frame.settings.ssao.baked_texels)
        key = (id(scene), radius, texels)
        if key == self._key:
            frame.stats["ao_bake_s"] = 0.0
            return
        self.release()
        baked = bake(scene, radius, SAMPLES, texels_per_radius=texels)
        frame.stats["ao_bake_s"] = baked.seconds
        frame.stats["ao_bake_cached"] = baked.cached
        ctx = frame.ctx
        h, w = baked.lightmap.shape
        self._lightmap = ctx.texture((w, h), 1, np.ascontiguousarray(baked.lightmap, np.float32).tobytes(), dtype="f4")
        self._lightmap.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self._lightmap.repeat_x = self._lightmap.repeat_y = False
        for inst, vmap, idx, uv in zip(scene.instances, baked.vertex_map, baked.indices, baked.uvs):
            mesh = scene.meshes[inst.mesh]
            data = np.concatenate([mesh.positions[vmap].astype(np.float32), uv.astype(np.float32)], axis=1)
            self._buffers.append((ctx.buffer(np.ascontiguousarray(data).tobytes() or b"\0" * 20),
                                  ctx.buffer(np.ascontiguousarray(idx, np.uint32).tobytes() or b"\0" * 12)))
        self._key, self._baked = key, baked

    def _vao(self, program, k: int):
        vao = self._vaos.get((program.glo, k))
        if vao is None:
            vbo, ibo = self._buffers[k]
            vao = self._vaos[(program.glo, k)] = frame_vao(program, vbo, ibo)
        return vao

    def execute(self, frame) -> None:
        self._ensure(frame)
        cam = frame.camera
        source = frame.alias("ao")  # screen-space AO, where it ran this frame
        size = {"u_size": tuple(float(v) for v in frame.size)}
        draw_fullscreen(frame, "baked_ao.frag", defines={"COPY": 1}, inputs={"u_ao": Sampled(source, fallback="white")},
                        outputs=("ao_baked",), uniforms=size)
        program = frame.shaders.program("baked_ao.vert", "baked_ao.frag")
        fbo = frame.pool.framebuffer(("ao_baked",))
        fbo.use()
        ctx = frame.ctx
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        self._lightmap.use(0)
        frame.target_or(source, "white").use(1)
        frame.pool.texture("vdepth").use(2)
        for name, unit in (("u_lightmap", 0), ("u_ao", 1), ("u_vdepth", 2)):
            program[name].value = unit
        program["u_size"].value = size["u_size"]
        program["u_view_proj"].write(transforms.gl_bytes(cam.gl_view_proj_rel))
        program["u_cam_forward"].value = tuple(float(v) for v in cam.forward)
        draws = 0
        for k, matrix in enumerate(frame.pose.matrices):
            if not len(self._baked.indices[k]) or k in frame.pose.hidden:
                continue
            model = np.asarray(matrix, np.float64)
            # Cull as the G-buffer does, so that the back of a thin or two-faced surface never
            # writes over the front's AO where both match the depth.
            material = frame.scene.materials[frame.scene.meshes[frame.scene.instances[k].mesh].material]
            if material.double_sided:
                ctx.disable(moderngl.CULL_FACE)
            else:
                ctx.enable(moderngl.CULL_FACE)
                ctx.front_face = "cw" if np.linalg.det(model[:3, :3]) < 0.0 else "ccw"
            program["u_model"].write(transforms.gl_bytes(cam.relative(model)))
            self._vao(program, k).render(moderngl.TRIANGLES)
            draws += 1
        ctx.disable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        frame.stats["baked_ao_draws"] = draws


def frame_vao(program, vbo, ibo):
    return program.ctx.vertex_array(program, [(vbo, "3f 2f", "in_position", "in_lightmap_uv")], index_buffer=ibo,
                                    index_element_size=4)
