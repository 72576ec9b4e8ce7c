"""A scene's meshes and textures on the GPU, and the draw loop that the geometry passes share."""

from __future__ import annotations

import moderngl
import numpy as np

from viewer.render import blend_order
from viewer.render.camera import FrameCamera
from viewer.scene import transforms
from viewer.scene.model import Material, Scene, Texture
from viewer.scene.pose import Pose

VERTEX_FORMAT = "3f 3f 2f 4f"
VERTEX_ATTRIBUTES = ("in_position", "in_normal", "in_uv", "in_tangent")
ALPHA_MODE_INDEX = {"OPAQUE": 0, "MASK": 1, "BLEND": 2}
OPAQUE_MODES = ("OPAQUE", "MASK")  # in the G-buffer; BLEND is drawn after lighting by the transparent pass
GL_SRGB8_ALPHA8 = 0x8C43

# Texture units used by common/material.glsl.
MATERIAL_UNITS = {"u_base_color_tex": 0, "u_mr_tex": 1, "u_normal_tex": 2, "u_occlusion_tex": 3, "u_emissive_tex": 4}


class GpuMesh:
    def __init__(self, ctx: moderngl.Context, mesh):
        data = np.concatenate([mesh.positions, mesh.normals, mesh.uvs, mesh.tangents], axis=1).astype(np.float32)
        self.vbo = ctx.buffer(np.ascontiguousarray(data).tobytes()) if len(data) else None
        self.ibo = ctx.buffer(np.ascontiguousarray(mesh.indices, dtype=np.uint32).tobytes()) if mesh.triangle_count else None
        self.material = mesh.material
        self.count = mesh.triangle_count * 3
        self._vaos: dict[int, moderngl.VertexArray] = {}
        self.ctx = ctx
        self.mesh = mesh
        # Triangles back to front, for blending, per instance (each sees the mesh from its own
        # eye): instance -> [eye the order was made for, index buffer, {program: VAO}].
        self._sorted: dict[int, list] = {}

    def vao(self, program: moderngl.Program) -> moderngl.VertexArray | None:
        if self.vbo is None or self.ibo is None:
            return None
        key = program.glo
        if key not in self._vaos:
            self._vaos[key] = self.ctx.vertex_array(program, [(self.vbo, *buffer_layout(program, VERTEX_FORMAT, VERTEX_ATTRIBUTES))],
                                                    index_buffer=self.ibo, index_element_size=4)
        return self._vaos[key]

    def sorted_vao(self, program: moderngl.Program, eye: np.ndarray, instance: int, positions: np.ndarray) -> moderngl.VertexArray | None:
        """A VAO that draws the triangles farthest first from `eye` (mesh space) for one instance,
        whose vertices are at `positions` in its pose, re-sorted only when that instance's eye
        moved; None for a mesh too big to sort (blend_order.triangle_order)."""
        if self.vbo is None or self.ibo is None:
            return None
        entry = self._sorted.get(instance)
        if entry is None or eye.tobytes() != entry[0]:
            triangles = blend_order.triangle_order(positions, self.mesh.indices, eye)
            if triangles is None:
                return None
            if entry is None:
                entry = self._sorted[instance] = [None, self.ctx.buffer(reserve=triangles.nbytes), {}]
            entry[1].write(triangles.tobytes())
            entry[0] = eye.tobytes()
        vaos = entry[2]
        if program.glo not in vaos:
            vaos[program.glo] = self.ctx.vertex_array(
                program, [(self.vbo, *buffer_layout(program, VERTEX_FORMAT, VERTEX_ATTRIBUTES))],
                index_buffer=entry[1], index_element_size=4)
        return vaos[program.glo]

    def release(self) -> None:
        for vao in list(self._vaos.values()) + [v for e in self._sorted.values() for v in e[2].values()]:
            vao.release()
        for b in [self.vbo, self.ibo] + [e[1] for e in self._sorted.values()]:
            if b is not None:
                b.release()


def buffer_layout(program: moderngl.Program, fmt: str, names: tuple[str, ...]) -> tuple:
    """A moderngl buffer format and attribute names for the attributes `program` uses.

    The GLSL compiler drops unused attributes; their bytes are skipped ('3f' -> '12x').
    A trailing '/i' (per instance) in `fmt` is kept."""
    per = "/i" if fmt.endswith("/i") else ""
    parts = fmt[: len(fmt) - len(per)].split()
    kept = [n for n in names if n in program]
    layout = " ".join(f if n in program else f"{int(f[:-1]) * 4}x" for f, n in zip(parts, names))
    return (layout + per, *kept)


class GpuScene:
    """Uploads meshes and textures once; `draw` issues one draw per instance."""

    def __init__(self, ctx: moderngl.Context, scene: Scene):
        self.ctx = ctx
        self.scene = scene
        self.meshes = [GpuMesh(ctx, m) for m in scene.meshes]
        self._textures: dict[tuple[int, bool], moderngl.Texture] = {}
        white = np.full((1, 1, 4), 255, np.uint8)
        flat = np.array([[[128, 128, 255, 255]]], np.uint8)
        self.white_srgb = self._upload(Texture("white", white), True)
        self.white = self._upload(Texture("white", white), False)
        self.flat_normal = self._upload(Texture("flat", flat), False)

    # ---- textures -----------------------------------------------------------------------
    def _upload(self, tex: Texture, srgb: bool) -> moderngl.Texture:
        key = (id(tex), srgb)
        if key not in self._textures:
            # Image row 0 is the top; GL's first row is v = 0, the bottom.
            pixels = np.ascontiguousarray(np.flipud(tex.pixels))
            kw = {"internal_format": GL_SRGB8_ALPHA8} if srgb else {}
            t = self.ctx.texture(tex.size, 4, pixels.tobytes(), **kw)
            t.build_mipmaps()
            t.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            self._textures[key] = t
        return self._textures[key]

    def bind_material(self, program: moderngl.Program, mat: Material, settings) -> None:
        use_tex = settings.materials.textures
        anisotropy = float(settings.materials.anisotropy)

        def pick(tex: Texture | None, srgb: bool, default: moderngl.Texture) -> moderngl.Texture:
            if tex is None or not use_tex:
                return default
            t = self._upload(tex, srgb)
            if t.anisotropy != anisotropy:
                t.anisotropy = anisotropy
            return t

        pick(mat.base_color_texture, True, self.white_srgb).use(MATERIAL_UNITS["u_base_color_tex"])
        pick(mat.metallic_roughness_texture, False, self.white).use(MATERIAL_UNITS["u_mr_tex"])
        normal_map = mat.normal_texture is not None and use_tex and settings.materials.normal_maps
        pick(mat.normal_texture if normal_map else None, False, self.flat_normal).use(MATERIAL_UNITS["u_normal_tex"])
        pick(mat.occlusion_texture, False, self.white).use(MATERIAL_UNITS["u_occlusion_tex"])
        pick(mat.emissive_texture, True, self.white_srgb).use(MATERIAL_UNITS["u_emissive_tex"])
        emissive = np.asarray(mat.emissive, dtype=np.float64) * mat.emissive_strength
        set_uniforms(program, {
            "u_base_color": tuple(float(c) for c in mat.base_color),
            "u_metallic": float(mat.metallic),
            "u_roughness": float(mat.roughness),
            "u_emissive": tuple(float(c) for c in np.clip(emissive, 0.0, 65504.0)),
            "u_normal_scale": float(mat.normal_scale),
            "u_occlusion_strength": float(mat.occlusion_strength) if use_tex else 0.0,
            "u_alpha_cutoff": float(mat.alpha_cutoff),
            "u_alpha_mode": ALPHA_MODE_INDEX.get(mat.alpha_mode, 0),
            "u_use_normal_map": bool(normal_map),
            "u_double_sided": bool(mat.double_sided),
            **MATERIAL_UNITS,
        })

    # ---- drawing ------------------------------------------------------------------------
    def draw(self, program: moderngl.Program, camera: FrameCamera, settings, pose: Pose,
             alpha_modes=("OPAQUE", "MASK", "BLEND"), previous: Pose | None = None) -> int:
        """Draw every instance in `pose` whose material's alpha mode is listed; returns the draw
        count. `previous` is the pose one frame ago, for the velocity target."""
        set_uniforms(program, {"u_view_proj": transforms.gl_bytes(camera.gl_view_proj_rel)})
        draws = 0
        previous = previous.matrices if previous is not None else None
        for k, (inst, matrix) in enumerate(zip(self.scene.instances, pose.matrices)):
            gmesh = self.meshes[inst.mesh]
            mat = self.scene.materials[gmesh.material]
            vao = gmesh.vao(program)
            if vao is None or mat.alpha_mode not in alpha_modes:
                continue
            self._draw_one(program, vao, gmesh, mat, camera.relative(matrix), settings,
                           camera.relative(previous[k]) if previous is not None else None)
            draws += 1
        self.ctx.front_face = "ccw"
        return draws

    def draw_blended(self, program: moderngl.Program, camera: FrameCamera, settings, pose: Pose) -> dict:
        """Draw the alpha-BLEND instances of `pose` back to front, each small mesh's triangles too.
        Returns counts for the frame's stats."""
        set_uniforms(program, {"u_view_proj": transforms.gl_bytes(camera.gl_view_proj_rel)})
        picked = []
        for index, (inst, matrix) in enumerate(zip(self.scene.instances, pose.matrices)):
            gmesh = self.meshes[inst.mesh]
            if gmesh.vbo is None or gmesh.ibo is None or self.scene.materials[gmesh.material].alpha_mode != "BLEND":
                continue
            model = camera.relative(matrix)
            lo, hi = gmesh.mesh.local_bounds()
            centre = model[:3, :3] @ ((np.asarray(lo) + np.asarray(hi)) * 0.5) + model[:3, 3]
            picked.append((gmesh, model, centre, index))
        stats = {"blended_draws": len(picked), "blended_sorted": 0}
        if not picked:
            return stats
        for k in blend_order.instance_order(np.array([c for _, _, c, _ in picked])):
            gmesh, model, _, index = picked[k]
            vao = gmesh.sorted_vao(program, blend_order.local_eye(model), index, pose.local_positions(self.scene, index))
            stats["blended_sorted"] += vao is not None
            vao = vao or gmesh.vao(program)
            self._draw_one(program, vao, gmesh, self.scene.materials[gmesh.material], model, settings, None)
        self.ctx.front_face = "ccw"
        return stats

    def _draw_one(self, program, vao, gmesh: GpuMesh, mat: Material, model: np.ndarray, settings,
                  previous_model: np.ndarray | None) -> None:
        mirrored = np.linalg.det(model[:3, :3]) < 0.0
        if mat.double_sided:
            self.ctx.disable(moderngl.CULL_FACE)
        else:
            self.ctx.enable(moderngl.CULL_FACE)
            self.ctx.cull_face = "back"
        self.ctx.front_face = "cw" if mirrored else "ccw"
        set_uniforms(program, {
            "u_model": transforms.gl_bytes(model),
            "u_normal_matrix": transforms.gl_bytes(transforms.normal_matrix(model)),
        })
        if previous_model is not None:
            set_uniforms(program, {"u_prev_model": transforms.gl_bytes(previous_model)})
        self.bind_material(program, mat, settings)
        vao.render(moderngl.TRIANGLES, vertices=gmesh.count)

    def release(self) -> None:
        for m in self.meshes:
            m.release()
        for t in self._textures.values():
            t.release()
        self._textures.clear()


def set_uniforms(program: moderngl.Program, values: dict) -> None:
    """Set the uniforms a program declares; the GLSL compiler drops unused ones, so a missing
    name is normal and is skipped. bytes values are written raw (matrices)."""
    for name, value in values.items():
        if name not in program:
            continue
        member = program[name]
        if isinstance(value, (bytes, bytearray)):
            member.write(value)
        else:
            member.value = value
