"""A scene's meshes and textures on the GPU, and the draw loop that the geometry passes share.

Draws are instanced: every instance of a mesh that is in view and placed the same way round
(mirrored or not) goes in one draw call, its matrices read per instance from a buffer, so the
cost of a frame does not grow with the node count (20,000 instances of one mesh are one draw).
Instances are culled against the view frustum on the CPU and drawn nearest first, which spares
the fragment work of surfaces that would be hidden. A material's program has the texture reads
it needs compiled in and no others (common/material.glsl): a 1x1 stand-in texture costs its
fetch on software GL. Likewise its vertex program has only the vertex data the mesh has (a
second UV set, colours). A skinned or morphed instance is moved once per frame by a compute
pass (viewer/render/gpu/deform_buffers.py) and drawn on its own from the vertices it wrote.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import moderngl
import numpy as np

from viewer.render import blend_order
from viewer.render.camera import FrameCamera, frustum_planes
from viewer.render.gpu import gl_raw
from viewer.render.gpu.deform_buffers import DEFORMED_ATTRIBUTES, DEFORMED_FORMAT, Deformer, influence_bytes, morph_delta_bytes
from viewer.scene import transforms
from viewer.scene.material_features import FEATURE_SLOTS
from viewer.scene.model import Material, Scene, Texture
from viewer.scene.pose import Pose

VERTEX_FORMAT = "3f 3f 2f 4f"
VERTEX_ATTRIBUTES = ("in_position", "in_normal", "in_uv", "in_tangent")
INSTANCE_FORMAT = "16f 16f/i"  # see InstanceTable
INSTANCE_ATTRIBUTES = ("in_model", "in_prev_model")
INSTANCE_FLOATS = 32
ALPHA_MODE_INDEX = {"OPAQUE": 0, "MASK": 1, "BLEND": 2}
OPAQUE_MODES = ("OPAQUE", "MASK")  # in the G-buffer; BLEND is drawn after lighting by the transparent pass
FORWARD_MODES = ("BLEND", "TRANSMIT")  # Material.draw_mode: drawn sorted by the transparent pass
GL_SRGB8_ALPHA8 = 0x8C43

# Texture units used by common/material.glsl, and the define that compiles each read in: the core
# five, then the material extensions' (viewer/scene/material_features.py: FEATURE_SLOTS, in order).
MATERIAL_UNITS = {"u_base_color_tex": 0, "u_mr_tex": 1, "u_normal_tex": 2, "u_occlusion_tex": 3, "u_emissive_tex": 4,
                  **{f"u_{slot}_tex": 5 + k for k, slot in enumerate(FEATURE_SLOTS)}}
TEXTURE_DEFINES = {"u_base_color_tex": "HAS_BASE_COLOR_TEX", "u_mr_tex": "HAS_MR_TEX", "u_normal_tex": "HAS_NORMAL_TEX",
                   "u_occlusion_tex": "HAS_OCCLUSION_TEX", "u_emissive_tex": "HAS_EMISSIVE_TEX",
                   **{f"u_{slot}_tex": f"HAS_{slot.upper()}_TEX" for slot in FEATURE_SLOTS}}
SRGB_SAMPLERS = {"u_base_color_tex", "u_emissive_tex", *(f"u_{slot}_tex" for slot, (_, _, srgb) in FEATURE_SLOTS.items() if srgb)}
ALL_SLOTS = Material.SLOTS + tuple(FEATURE_SLOTS)  # u_uv_set / u_uv_transform indices

Programs = Callable[[dict], moderngl.Program]  # texture defines -> the pass's program with them


def feature_uniforms(mat: Material) -> dict:
    """common/material.glsl's uniforms of the material extensions: the material's, or the
    neutral values where it has none (a scene's programs read them wherever any material has the
    feature; set_uniforms skips those a program does not have)."""
    from viewer.scene.material_features import Anisotropy, Clearcoat, Iridescence, Sheen, Specular, Transmission, Volume

    spec = mat.specular or Specular()
    coat = mat.clearcoat or Clearcoat()
    sheen = mat.sheen or Sheen()
    film = mat.iridescence or Iridescence()
    aniso = mat.anisotropy or Anisotropy()
    f0 = 1.0 if spec.ior == 0.0 else ((spec.ior - 1.0) / (spec.ior + 1.0)) ** 2  # an ior of 0: F0 = 1 (the extension)
    out = {
        "u_specular_color": tuple(float(c) * f0 for c in spec.color), "u_specular_factor": float(spec.factor),
        "u_clearcoat": float(coat.factor), "u_clearcoat_roughness": float(coat.roughness),
        "u_clearcoat_normal_scale": float(coat.normal_scale),
        "u_sheen_color": tuple(float(c) for c in sheen.color), "u_sheen_roughness": float(sheen.roughness),
        "u_iridescence": float(film.factor), "u_iridescence_ior": float(film.ior),
        "u_iridescence_thickness": (float(film.thickness_min), float(film.thickness_max)),
        "u_anisotropy": float(aniso.strength),
        "u_anisotropy_rotation": (float(np.cos(aniso.rotation)), float(np.sin(aniso.rotation))),
    }
    dt = mat.diffuse_transmission
    out.update(u_diffuse_transmission=float(dt.factor) if dt is not None else 0.0,
               u_diffuse_transmission_color=tuple(float(c) for c in dt.color) if dt is not None else (1.0, 1.0, 1.0))
    if mat.transmissive:
        volume = mat.volume or Volume()
        ior = spec.ior if spec.ior >= 1.0 else 1.0  # an ior of 0 (F0 = 1) reflects everything: no bending to do
        # (bounded: a valid 1e30 thickness or 1e-30 attenuation distance would overflow float32,
        # and 0 x Inf is NaN; 1e9 world units is beyond any frame, 1e9 per unit absorbs all)
        out.update(u_transmission=float((mat.transmission or Transmission()).factor), u_thickness=min(float(volume.thickness), 1e9),
                   u_absorption=tuple(min(float(c), 1e9) for c in volume.absorption()), u_ior=min(float(ior), 1e6),
                   u_dispersion=float(volume.dispersion))
    if mat.spec_gloss is not None:
        out.update(u_sg_specular=tuple(float(c) for c in mat.spec_gloss.specular),
                   u_sg_glossiness=float(mat.spec_gloss.glossiness))
    return out


def mesh_defines(mesh) -> dict:
    """The vertex program variant a mesh needs (shaders/mesh.vert)."""
    d = {}
    if mesh.uvs1 is not None:
        d["HAS_UV1"] = 1
    if mesh.colors is not None:
        d["HAS_COLOR"] = 1
    if mesh.deforms:
        d["DEFORMED"] = 1
    if mesh.flat_normals:
        d["FLAT_NORMALS"] = 1
    return d


def _extra_vertex_data(mesh) -> tuple[np.ndarray | None, str, tuple[str, ...]]:
    """The optional per-vertex attributes as one float32 block, its format and attribute names."""
    parts, fmt, names = [], [], []
    for values, name in ((mesh.uvs1, "in_uv1"), (mesh.colors, "in_color")):
        if values is not None:
            parts.append(values.astype(np.float32))
            fmt.append(f"{values.shape[1]}f")
            names.append(name)
    if not parts:
        return None, "", ()
    return np.ascontiguousarray(np.concatenate(parts, axis=1)), " ".join(fmt), tuple(names)


def _deformed_layout(program) -> tuple:
    """The deform pass's output (DEFORMED_FORMAT: four vec4 per vertex) for what `program` reads."""
    parts, names = [], []
    for fmt, name in zip(DEFORMED_FORMAT.split(" / "), DEFORMED_ATTRIBUTES):
        if declares(program, name):
            parts.append(fmt)
            names.append(name)
        else:
            parts.append("16x")
    return (" ".join(parts), *names)


class GpuMesh:
    def __init__(self, ctx: moderngl.Context, mesh):
        data = np.concatenate([mesh.positions, mesh.normals, mesh.uvs, mesh.tangents], axis=1).astype(np.float32)
        self.vbo = ctx.buffer(np.ascontiguousarray(data).tobytes()) if len(data) else None
        self.ibo = ctx.buffer(np.ascontiguousarray(mesh.indices, dtype=np.uint32).tobytes()) if mesh.triangle_count else None
        extra, self.extra_format, self.extra_names = _extra_vertex_data(mesh)
        self.extra_vbo = ctx.buffer(extra.tobytes()) if extra is not None and len(extra) else None
        self.deltas = ctx.buffer(morph_delta_bytes(mesh)) if mesh.morph_targets and len(mesh.positions) else None
        self.influences = ctx.buffer(influence_bytes(mesh)) if mesh.skinned and len(mesh.positions) else None
        self.defines = mesh_defines(mesh)
        self.deforms = mesh.deforms
        self.count = mesh.triangle_count * 3
        self.ctx = ctx
        self.mesh = mesh
        self._vaos: dict[tuple[int, int], moderngl.VertexArray] = {}  # (program, instance buffer) -> VAO
        # Triangles back to front, for blending, per instance (each sees the mesh from its own
        # eye): instance -> [eye the order was made for, index buffer, {program: VAO}].
        self._sorted: dict[int, list] = {}

    @property
    def drawable(self) -> bool:
        return self.vbo is not None and self.ibo is not None

    def _content(self, program, instances) -> list:
        """Vertex arrays for `program`: the mesh's vertices with per-instance matrices from
        `instances`, or for a deformed mesh, the positions, normals and tangents that the
        deform pass wrote into `instances` (UVs and the optional data still from the mesh)."""
        if self.deforms:
            rest = (" ".join(f if n == "in_uv" else f"{int(f[:-1]) * 4}x" for f, n in zip(VERTEX_FORMAT.split(), VERTEX_ATTRIBUTES)),
                    *(("in_uv",) if declares(program, "in_uv") else ()))
            content = [(self.vbo, *rest), (instances, *_deformed_layout(program))]
        else:
            content = [(self.vbo, *buffer_layout(program, VERTEX_FORMAT, VERTEX_ATTRIBUTES)),
                       (instances, *buffer_layout(program, INSTANCE_FORMAT, INSTANCE_ATTRIBUTES))]
        if self.extra_vbo is not None and any(declares(program, n) for n in self.extra_names):
            content.append((self.extra_vbo, *buffer_layout(program, self.extra_format, self.extra_names)))
        return [c for c in content if len(c) > 2]  # (buffer, format, at least one attribute)

    @property
    def material(self) -> int:
        """The mesh's material now (a KHR_materials_variants selection changes it)."""
        return self.mesh.material

    def vao(self, program: moderngl.Program, instances: moderngl.Buffer) -> moderngl.VertexArray:
        key = (program.glo, instances.glo)
        if key not in self._vaos:
            self._vaos[key] = self.ctx.vertex_array(program, self._content(program, instances), index_buffer=self.ibo,
                                                    index_element_size=4)
        return self._vaos[key]

    def forget(self, instances: moderngl.Buffer) -> None:
        """Release the VAOs over an instance buffer that is about to be released."""
        for key in [k for k in self._vaos if k[1] == instances.glo]:
            self._vaos.pop(key).release()

    def sorted_vao(self, program: moderngl.Program, instances: moderngl.Buffer, eye: np.ndarray, instance: int,
                   positions: np.ndarray) -> moderngl.VertexArray | None:
        """A VAO that draws the triangles farthest first from `eye` (mesh space) for one instance,
        whose vertices are at `positions` in its pose, re-sorted only when that instance's eye
        moved; None for a mesh too big to sort (blend_order.triangle_order)."""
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
            vaos[program.glo] = self.ctx.vertex_array(program, self._content(program, instances), index_buffer=entry[1],
                                                      index_element_size=4)
        return vaos[program.glo]

    def release(self) -> None:
        for vao in list(self._vaos.values()) + [v for e in self._sorted.values() for v in e[2].values()]:
            vao.release()
        for b in [self.vbo, self.ibo, self.extra_vbo, self.deltas, self.influences] + [e[1] for e in self._sorted.values()]:
            if b is not None:
                b.release()


def buffer_layout(program: moderngl.Program, fmt: str, names: tuple[str, ...]) -> tuple:
    """A moderngl buffer format and attribute names for the attributes `program` uses.

    The GLSL compiler drops unused attributes; their bytes are skipped ('3f' -> '12x').
    A trailing '/i' (per instance) in `fmt` is kept."""
    per = "/i" if fmt.endswith("/i") else ""
    parts = fmt[: len(fmt) - len(per)].split()
    kept = [n for n in names if declares(program, n)]
    layout = " ".join(f if declares(program, n) else f"{int(f[:-1]) * 4}x" for f, n in zip(parts, names))
    return (layout + per, *kept)


TABLES_KEPT = 8  # cameras a frame draws instances for: the view, up to 4 cascades, a guard band, layers


@dataclass(frozen=True)
class Placements:
    """A pose's (K, 4, 4) world matrices and what the draws derive from them alone: the matrices
    as float32 rows in GLSL's column-major order (translations still absolute), the
    translations apart (float64, for the camera-relative subtraction), determinants, and world
    bounding spheres."""

    world: np.ndarray
    columns: np.ndarray  # (K, 16) float32
    translation: np.ndarray  # (K, 3) float64
    det: np.ndarray
    centre: np.ndarray
    radius: np.ndarray

    @staticmethod
    def of(world: np.ndarray, local_bounds) -> "Placements":
        a = world[:, :3, :3]
        lo, hi = local_bounds
        translation = np.ascontiguousarray(world[:, :3, 3])
        centre = np.einsum("kij,kj->ki", a, (lo + hi) * 0.5) + translation
        radius = np.linalg.norm(hi - lo, axis=1) * 0.5 * np.sqrt((a * a).sum(axis=1).max(axis=1))  # longest column
        columns = world.transpose(0, 2, 1).reshape(len(world), 16).astype(np.float32)
        return Placements(world, columns, translation, np.linalg.det(a), centre, radius)


class InstanceTable:
    """Every instance of a pose as the instanced draws read it, built with numpy in one go: per
    instance its model matrix (mesh -> camera-relative world, float64 until the cast) and
    previous model matrix, float32 in GLSL's column-major order (the vertex shader derives the
    normal matrix); whether it is mirrored; its distance; whether its bounding sphere touches the
    view frustum."""

    def __init__(self, gpu: "GpuScene", camera: FrameCamera, pose: Pose, previous: Pose | None):
        k = len(gpu.scene.instances)
        placed = gpu.placements(pose.matrices)
        self._world = placed.world
        self._camera_position = np.asarray(camera.position, dtype=np.float64)
        # Camera-relative: translation(-camera) @ M, exactly, for affine M; the subtraction is
        # done in float64 on the translations alone, then cast once.
        rows = np.empty((k, INSTANCE_FLOATS), np.float32)
        rows[:, 0:16] = placed.columns
        rows[:, 12:15] = placed.translation - self._camera_position
        if previous is None:
            rows[:, 16:32] = rows[:, 0:16]
        else:
            prev = np.asarray(previous.matrices, dtype=np.float64).reshape(k, 4, 4)
            rows[:, 16:32] = prev.transpose(0, 2, 1).reshape(k, 16)
            rows[:, 28:31] = prev[:, :3, 3] - self._camera_position
        self.rows = rows
        self.hidden = pose.hidden
        self.variant = gpu.scene.variant  # its draw groups follow the materials' alpha modes
        self.mirrored = placed.det < 0.0
        centre = placed.centre - self._camera_position
        self.centre = centre
        self.distance = np.sqrt(np.einsum("ki,ki->k", centre, centre))  # the camera is at the origin
        planes = frustum_planes(camera.view_proj_rel)
        # A deformed instance's vertices go where its joints and weights take them: not culled.
        self.groups: dict = {}  # alpha modes -> the draw groups (GpuScene._groups), made once per table
        self.visible = ((centre @ planes[:, :3].T + planes[:, 3]) >= -placed.radius[:, None]).all(axis=1) | gpu.instance_deforms
        if pose.hidden:  # KHR_node_visibility: hidden nodes' instances are not drawn at all
            self.visible[list(pose.hidden)] = False

    def model_rel(self, k: int) -> np.ndarray:
        """Instance k's model matrix relative to the camera, float64."""
        m = self._world[k].copy()
        m[:3, 3] -= self._camera_position
        return m


class GpuScene:
    """Uploads meshes and textures once; `draw` issues one instanced draw per mesh and handedness."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, shaders=None):
        self.ctx = ctx
        self.scene = scene
        self.shaders = shaders  # viewer.render.gpu.shaders.ShaderLibrary: the deform pass's compute shader
        self.meshes = [GpuMesh(ctx, m) for m in scene.meshes]
        self._textures: dict[tuple[int, bool], moderngl.Texture] = {}
        white = np.full((1, 1, 4), 255, np.uint8)
        flat = np.array([[[128, 128, 255, 255]]], np.uint8)
        self.white_srgb = self._upload(Texture("white", white), True)
        self.white = self._upload(Texture("white", white), False)
        self.flat_normal = self._upload(Texture("flat", flat), False)
        # (mesh, mirrored) -> (instance-row buffer, the table and group whose rows it holds)
        self._instances: dict[tuple[int, bool], tuple[moderngl.Buffer, InstanceTable, np.ndarray]] = {}
        self._single: moderngl.Buffer | None = None  # one instance, for the blended draws
        self._placements_key: tuple = ()
        self._tables: dict = {}  # (camera, no previous pose) -> (matrices, previous matrices, InstanceTable)
        self._placements: Placements | None = None
        bounds = [scene.meshes[i.mesh].local_bounds() for i in scene.instances]
        self.local_bounds = (np.array([b[0] for b in bounds]).reshape(-1, 3), np.array([b[1] for b in bounds]).reshape(-1, 3))
        self.instance_mesh = np.array([i.mesh for i in scene.instances], dtype=np.int64)
        self.mesh_drawable = np.array([m.drawable for m in self.meshes], dtype=bool)
        self._alpha = ("none yet", None)  # (the variant it was made for, mesh -> alpha mode)
        self.instance_deforms = np.array([scene.meshes[i.mesh].deforms for i in scene.instances], dtype=bool)
        self.deform = Deformer(ctx, scene, self.meshes) if self.instance_deforms.any() else None

    @property
    def mesh_alpha(self) -> np.ndarray:
        """Each mesh's material's draw mode (Material.draw_mode: its alpha mode, or TRANSMIT), for
        the variant selected now."""
        if self._alpha[0] != self.scene.variant:
            self._alpha = (self.scene.variant, np.array([self.scene.materials[m.material].draw_mode
                                                         for m in self.scene.meshes], dtype=object))
        return self._alpha[1]

    # ---- textures -----------------------------------------------------------------------
    def _upload(self, tex: Texture, srgb: bool) -> moderngl.Texture:
        key = (id(tex), srgb)
        if key not in self._textures:
            # Image row 0 is the top; GL's first row is v = 0, the bottom.
            pixels = np.ascontiguousarray(np.flipud(tex.pixels))
            kw = {"internal_format": GL_SRGB8_ALPHA8} if srgb else {}
            t = self.ctx.texture(tex.size, 4, pixels.tobytes(), **kw)
            s = tex.sampler
            if s.min_filter not in (moderngl.NEAREST, moderngl.LINEAR):
                t.build_mipmaps()
            t.filter = (s.min_filter, s.mag_filter)
            gl_raw.texture_wrap(t, s.wrap_s, s.wrap_t)
            self._textures[key] = t
        return self._textures[key]

    @staticmethod
    def material_textures(mat: Material, settings) -> dict[str, Texture]:
        """The textures a material samples with these settings, by sampler."""
        if not settings.materials.textures:
            return {}
        slots = {"u_base_color_tex": mat.base_color_texture, "u_mr_tex": mat.metallic_roughness_texture,
                 "u_normal_tex": mat.normal_texture if settings.materials.normal_maps else None,
                 "u_occlusion_tex": mat.occlusion_texture, "u_emissive_tex": mat.emissive_texture}
        for slot, tex in mat.feature_textures.items():
            if slot != "clearcoat_normal" or settings.materials.normal_maps:
                slots[f"u_{slot}_tex"] = tex
        return {k: v for k, v in slots.items() if v is not None}

    @classmethod
    def texture_defines(cls, mat: Material, settings) -> dict:
        """The defines that compile in the reads of the textures a material has (and no others:
        a missing texture is its factor alone, exactly what a 1x1 white stand-in would give), and
        the per-material workflows (specular-glossiness, unlit)."""
        out = {TEXTURE_DEFINES[k]: 1 for k in cls.material_textures(mat, settings)}
        if mat.spec_gloss is not None:
            out["SPEC_GLOSS"] = 1
            if settings.materials.spec_gloss_diffuse == "sample-viewer":
                out["SPEC_GLOSS_WHOLE_DIFFUSE"] = 1
        if mat.unlit:
            out["UNLIT"] = 1
        if mat.transmissive:  # (TRANSMIT or BLEND: the transparent pass's program looks through the opaque frame)
            out["TRANSMISSION"] = 1
            if mat.volume is not None and mat.volume.active(mat.feature_textures):
                out["VOLUME"] = 1
                if mat.volume.dispersion > 0.0:
                    out["DISPERSION"] = 1
        return out

    def bind_material(self, program: moderngl.Program, mat: Material, settings) -> None:
        anisotropy = float(settings.materials.anisotropy)
        textures = self.material_textures(mat, settings)
        # Upload first (an upload binds the new texture to set its wrap modes), then bind.
        uploaded = {sampler: self._upload(tex, sampler in SRGB_SAMPLERS) for sampler, tex in textures.items()}
        for sampler, t in uploaded.items():
            if t.anisotropy != anisotropy:
                t.anisotropy = anisotropy
            t.use(MATERIAL_UNITS[sampler])
        emissive = np.asarray(mat.emissive, dtype=np.float64) * mat.emissive_strength
        set_uniforms(program, {
            "u_base_color": tuple(float(c) for c in mat.base_color),
            "u_metallic": float(mat.metallic),
            "u_roughness": float(mat.roughness),
            "u_emissive": tuple(float(c) for c in np.clip(emissive, 0.0, 65504.0)),
            "u_normal_scale": float(mat.normal_scale),
            "u_occlusion_strength": float(mat.occlusion_strength),
            "u_alpha_cutoff": float(mat.alpha_cutoff),
            "u_alpha_mode": ALPHA_MODE_INDEX.get(mat.alpha_mode, 0),
            "u_double_sided": bool(mat.double_sided),
            **feature_uniforms(mat),
            **MATERIAL_UNITS,
        })
        # Only the slots the program reads are active: the compiler shortens the arrays to them.
        n = _array_length(program, "u_uv_set")
        if n:
            program["u_uv_set"].value = [mat.uv_set(slot) for slot in ALL_SLOTS[:n]] if n > 1 else mat.uv_set(ALL_SLOTS[0])
        n = _array_length(program, "u_uv_transform")
        if n:
            program["u_uv_transform"].write(b"".join(np.asarray(mat.uv_transform(slot), np.float32).T.tobytes()
                                                     for slot in ALL_SLOTS[:n]))

    # ---- instances ----------------------------------------------------------------------
    def placements(self, matrices) -> "Placements":
        """The instance matrices of a pose stacked, with what is derived from them alone, made
        again only when a matrix changes: a static scene stacks its matrices once."""
        if matrices is not self._placements_key and (
                len(matrices) != len(self._placements_key)
                or not all(a is b for a, b in zip(matrices, self._placements_key))):
            self._placements_key = matrices if isinstance(matrices, tuple) else tuple(matrices)
            self._placements = Placements.of(np.asarray(matrices, dtype=np.float64).reshape(len(matrices), 4, 4),
                                             self.local_bounds)
        return self._placements

    def instance_table(self, camera: FrameCamera, pose: Pose, previous: Pose | None) -> InstanceTable:
        """The table for this camera and pose, built again only when either changes: a still view
        of a static scene (its cascades, guard band and layers too) reuses the last one."""
        key = (np.asarray(camera.position, np.float64).tobytes(), np.asarray(camera.view_proj_rel, np.float64).tobytes(),
               previous is None)
        prev = previous.matrices if previous is not None else None
        hit = self._tables.pop(key, None)
        if hit is not None and hit[0] is pose.matrices and hit[1] is prev and hit[2].hidden == pose.hidden \
                and hit[2].variant == self.scene.variant:
            self._tables[key] = hit  # most recently used last
            return hit[2]
        table = InstanceTable(self, camera, pose, previous)
        if len(self._tables) >= TABLES_KEPT:
            self._tables.pop(next(iter(self._tables)))  # the least recently used
        self._tables[key] = (pose.matrices, prev, table)
        return table

    def _instance_buffer(self, key: tuple[int, bool], table: InstanceTable, ks: np.ndarray) -> moderngl.Buffer:
        """The buffer of one group's instance rows, written only when the table or the group
        is not the one it holds (a still view draws the same rows every frame)."""
        held = self._instances.get(key)
        if held is not None and held[1] is table and held[2] is ks:
            return held[0]
        buf = held[0] if held is not None else None
        data = table.rows[ks].tobytes()
        if buf is None or buf.size < len(data):
            if buf is not None:
                self.meshes[key[0]].forget(buf)
                buf.release()
            buf = self.ctx.buffer(reserve=max(len(data), INSTANCE_FLOATS * 4))
        buf.write(data)
        self._instances[key] = (buf, table, ks)
        return buf

    # ---- drawing ------------------------------------------------------------------------
    def draw(self, programs: Programs, camera: FrameCamera, settings, pose: Pose, alpha_modes=("OPAQUE", "MASK", "BLEND"),
             previous: Pose | None = None, prepare: Callable[[moderngl.Program], None] | None = None,
             cull: bool = True, per_material: Callable[[Material], None] | None = None) -> int:
        """Draw every instance in `pose` whose material's alpha mode is listed and that is in view;
        returns the draw calls. `programs(defines)` gives the pass's program for a material's
        texture defines; `prepare(program)` sets what a pass sets once per program; `previous` is
        the pose one frame ago, for the velocity target. `cull=False` draws back faces of
        single-sided materials too (a shadow caster blocks light from either side). `per_material(mat)`
        sets what a pass sets per material before its draws (the G-buffer's stencil value)."""
        table = self.instance_table(camera, pose, previous)
        if self.deform is not None:
            self.deform.run(self.shaders, pose, previous, camera.position)
        prepared = set()
        draws = 0
        modes = tuple(alpha_modes)
        groups = table.groups.get(modes)
        if groups is None:
            groups = table.groups[modes] = self._groups(table, modes)
        for (mesh, mirrored), ks in groups:
            gmesh = self.meshes[mesh]
            mat = pose.material(self.scene, gmesh.material)
            program = self._program(programs, mat, gmesh, settings, camera, prepare, prepared)
            self._state(mat, mirrored)
            if not cull:
                self.ctx.disable(moderngl.CULL_FACE)
            self.bind_material(program, mat, settings)
            if per_material is not None:
                per_material(mat)
            if not gmesh.deforms:
                buf = self._instance_buffer((mesh, mirrored), table, ks)
                gmesh.vao(program, buf).render(moderngl.TRIANGLES, vertices=gmesh.count, instances=len(ks))
                draws += 1
                continue
            for k in ks:  # each from the vertices the deform pass made for it
                gmesh.vao(program, self.deform.outputs[int(k)]).render(moderngl.TRIANGLES, vertices=gmesh.count, instances=1)
                draws += 1
        self.ctx.front_face = "ccw"
        return draws

    def draw_positions(self, fragment: str, camera: FrameCamera, settings, pose: Pose,
                       prepare: Callable[[moderngl.Program], None] | None = None, cull: bool = True) -> int:
        """The opaque and alpha-masked instances for their positions only (shadow maps, depth
        layers): mesh.vert with `fragment`, a program decided by the vertex data alone (no material
        is read, so masked meshes count as opaque)."""
        return self.draw(lambda defines: self.shaders.program("mesh.vert", fragment, {
            k: v for k, v in defines.items() if k == "DEFORMED"}), camera, settings, pose, ("OPAQUE", "MASK"),
            prepare=prepare, cull=cull)

    def _single_row(self, row: np.ndarray) -> moderngl.Buffer:
        if self._single is None:
            self._single = self.ctx.buffer(reserve=INSTANCE_FLOATS * 4)
        self._single.write(row.tobytes())
        return self._single

    def _groups(self, table: InstanceTable, alpha_modes) -> list[tuple[tuple[int, bool], np.ndarray]]:
        """The instances to draw, grouped by (mesh, mirrored), nearest first within a group and
        groups in the order of their nearest instance. Vectorised: no loop over instances."""
        wanted = np.isin(self.mesh_alpha, list(alpha_modes)) & self.mesh_drawable
        ks = np.nonzero(table.visible & wanted[self.instance_mesh])[0]
        ks = ks[np.argsort(table.distance[ks], kind="stable")]
        keys = self.instance_mesh[ks] * 2 + table.mirrored[ks]
        firsts = np.unique(keys, return_index=True)[1]
        order = np.argsort(keys, kind="stable")  # each group's instances, still nearest first
        sorted_keys = keys[order]
        out = []
        for key in keys[np.sort(firsts)]:
            lo = np.searchsorted(sorted_keys, key, side="left")
            hi = np.searchsorted(sorted_keys, key, side="right")
            out.append(((int(key) // 2, bool(key % 2)), ks[order[lo:hi]]))
        return out

    def draw_blended(self, programs: Programs, camera: FrameCamera, settings, pose: Pose,
                     prepare: Callable[[moderngl.Program], None] | None = None) -> dict:
        """Draw the alpha-BLEND and the transmissive instances of `pose` back to front, one by one,
        each small mesh's triangles too. Returns counts for the frame's stats."""
        table = self.instance_table(camera, pose, None)
        if self.deform is not None:
            self.deform.run(self.shaders, pose, None, camera.position)
        picked = [k for k, inst in enumerate(self.scene.instances)
                  if self.meshes[inst.mesh].drawable and table.visible[k]
                  and self.scene.materials[self.meshes[inst.mesh].material].draw_mode in FORWARD_MODES]
        stats = {"blended_draws": len(picked), "blended_sorted": 0}
        if not picked:
            return stats
        prepared = set()
        for j in blend_order.instance_order(table.centre[picked]):
            k = picked[j]
            gmesh = self.meshes[self.scene.instances[k].mesh]
            mat = pose.material(self.scene, gmesh.material)
            program = self._program(programs, mat, gmesh, settings, camera, prepare, prepared)
            source = self.deform.outputs[k] if gmesh.deforms else self._single_row(table.rows[k])
            vao = gmesh.sorted_vao(program, source, blend_order.local_eye(table.model_rel(k)), k,
                                   pose.local_positions(self.scene, k))
            stats["blended_sorted"] += vao is not None
            self._state(mat, bool(table.mirrored[k]))
            self.bind_material(program, mat, settings)
            (vao or gmesh.vao(program, source)).render(moderngl.TRIANGLES, vertices=gmesh.count, instances=1)
        self.ctx.front_face = "ccw"
        return stats

    def _program(self, programs: Programs, mat: Material, gmesh: GpuMesh, settings, camera: FrameCamera, prepare,
                 prepared: set):
        program = programs({**self.texture_defines(mat, settings), **gmesh.defines})
        if program.glo not in prepared:
            set_uniforms(program, {"u_view_proj": transforms.gl_bytes(camera.gl_view_proj_rel)})
            if prepare is not None:
                prepare(program)
            prepared.add(program.glo)
        return program

    def _state(self, mat: Material, mirrored: bool) -> None:
        if mat.double_sided:
            self.ctx.disable(moderngl.CULL_FACE)
        else:
            self.ctx.enable(moderngl.CULL_FACE)
            self.ctx.cull_face = "back"
        self.ctx.front_face = "cw" if mirrored else "ccw"

    def release(self) -> None:
        for m in self.meshes:
            m.release()
        for b in [held[0] for held in self._instances.values()] + ([self._single] if self._single is not None else []):
            b.release()
        if self.deform is not None:
            self.deform.release()
        self._instances.clear()
        for t in self._textures.values():
            t.release()
        self._textures.clear()


def _array_length(program, name: str) -> int:
    return program[name].array_length if declares(program, name) else 0


def declares(program, name: str) -> bool:
    """Whether a program (or compute shader) has a uniform, sampler, block or attribute `name`.
    `name in program` would walk every member (moderngl defines no __contains__): a dict lookup."""
    members = getattr(program, "_members", None)
    return name in members if members is not None else name in program


def set_uniforms(program: moderngl.Program, values: dict) -> None:
    """Set the uniforms a program declares; the GLSL compiler drops unused ones, so a missing
    name is normal and is skipped. bytes values are written raw (matrices)."""
    members = getattr(program, "_members", None)
    for name, value in values.items():
        if not (name in members if members is not None else name in program):
            continue
        member = program[name]
        if isinstance(value, (bytes, bytearray)):
            member.write(value)
        elif isinstance(value, list) and getattr(member, "array_length", 1) < len(value):
            # The compiler shortened an array to the elements the shader reads.
            member.value = value[0] if member.array_length == 1 else value[:member.array_length]
        else:
            member.value = value
