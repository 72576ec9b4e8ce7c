"""Skinned and morphed instances moved on the GPU once per frame (shaders/deform.comp), into
one vertex buffer per instance that every geometry pass of the frame then draws like any mesh.

Skinning in the vertex shader would cost once per index the rasteriser fetches, in every pass
that draws the mesh, on one thread of llvmpipe's vertex stage; the compute pass costs once per
vertex, on every core. Joint matrices are made camera-relative in float64 before they become
float32, as model matrices are, so that a character far from the origin keeps its precision.
Each palette holds this frame's joints and then the previous frame's, relative to this frame's
camera, so that the velocity target sees the skinned motion; morph weights likewise.
"""

from __future__ import annotations

import numpy as np
import moderngl

from viewer.scene.pose import Pose

GROUP = 64  # deform.comp's local size
DEFORMED_FLOATS = 16  # per vertex out: position, normal, tangent, previous position (vec4 each)
DEFORMED_FORMAT = "3f 4x / 3f 4x / 4f / 3f 4x"  # per attribute, each a vec4 slot
DEFORMED_ATTRIBUTES = ("in_position", "in_normal", "in_tangent", "in_prev_position")


def morph_delta_bytes(mesh) -> bytes:
    """A mesh's (T, N, 3, 3) deltas as the [target][vertex][position, normal, tangent] vec4s."""
    d = mesh.morph_deltas
    out = np.zeros(d.shape[:3] + (4,), np.float32)
    out[..., :3] = d
    return out.tobytes()


def influence_bytes(mesh) -> bytes:
    """A skinned mesh's joints and weights as [vertex][set][joints vec4, weights vec4]."""
    n, width = mesh.joints.shape
    sets = width // 4
    out = np.zeros((n, sets, 2, 4), np.float32)
    out[:, :, 0] = mesh.joints.reshape(n, sets, 4)
    out[:, :, 1] = mesh.skin_weights.reshape(n, sets, 4)
    return out.tobytes()


def relative(matrices: np.ndarray, camera_position: np.ndarray) -> np.ndarray:
    """World matrices -> camera-relative, in float64: translation(-camera) @ M, exactly, for affine M."""
    rel = np.array(matrices, dtype=np.float64, copy=True)
    rel[..., :3, 3] -= camera_position
    return rel


class Deformer:
    """The deformed vertices of one scene's skinned and morphed instances, remade when the pose
    or the camera changes."""

    def __init__(self, ctx: moderngl.Context, scene, meshes):
        self.ctx, self.scene, self.meshes = ctx, scene, meshes
        self.instances = [k for k, i in enumerate(scene.instances) if scene.meshes[i.mesh].deforms]
        self.outputs = {k: ctx.buffer(reserve=max(len(scene.meshes[scene.instances[k].mesh].positions), 1) * DEFORMED_FLOATS * 4)
                        for k in self.instances}
        self.palette = ctx.buffer(reserve=64 * 2 * 12 * 4)
        self.weights = ctx.buffer(reserve=64 * 4)
        self.dummy = ctx.buffer(reserve=16)  # for the bindings a deformation does not use
        self._key = None

    def _write(self, name: str, data: bytes) -> moderngl.Buffer:
        buf = getattr(self, name)
        if buf.size < len(data):
            buf.release()
            buf = self.ctx.buffer(reserve=max(len(data), buf.size * 2))
            setattr(self, name, buf)
        buf.write(data)
        return buf

    def run(self, shaders, pose: Pose, previous: Pose | None, camera_position: np.ndarray) -> None:
        """Deform every instance for `pose` (and, given `previous`, its previous positions)."""
        motion = previous is not None
        key = self._key
        if key is not None and key[0] is pose and key[1] is (previous if motion else key[1]) \
                and key[2] == camera_position.tobytes() and (key[3] or not motion):
            return  # this frame's vertices are made already (with motion where it is asked for)
        cs = shaders.compute("deform.comp", {"MOTION_VECTORS": 1} if motion else {})
        before = previous if motion else pose
        for k in self.instances:
            self._deform(cs, k, pose, before, camera_position)
        self.ctx.memory_barrier()
        self._key = (pose, previous, camera_position.tobytes(), motion)

    def _deform(self, cs, k: int, pose: Pose, before: Pose, camera_position: np.ndarray) -> None:
        scene = self.scene
        inst = scene.instances[k]
        mesh = scene.meshes[inst.mesh]
        gmesh = self.meshes[inst.mesh]
        sets = mesh.joints.shape[1] // 4 if mesh.skinned and inst.skin is not None else 0
        uniforms = {"u_vertices": len(mesh.positions), "u_skin_sets": sets, "u_morph_targets": mesh.morph_targets}
        gmesh.vbo.bind_to_storage_buffer(0)
        (gmesh.influences or self.dummy).bind_to_storage_buffer(1)
        if sets:
            now = relative(pose.joints[inst.skin], camera_position)
            prev = relative(before.joints.get(inst.skin, pose.joints[inst.skin]), camera_position)
            rows = np.ascontiguousarray(np.concatenate([now, prev])[:, :3, :], dtype=np.float32)  # 3 rows per joint
            self._write("palette", rows.tobytes()).bind_to_storage_buffer(2)
            uniforms["u_joint_count"] = len(now)
        else:
            self.dummy.bind_to_storage_buffer(2)
            for name, p in (("u_model", pose), ("u_prev_model", before)):
                if name in cs._members:  # GLSL mat4: column-major
                    m = relative(np.asarray(p.matrices[k]), camera_position)
                    cs[name].write(np.ascontiguousarray(m.T, dtype=np.float32).tobytes())
        if mesh.morph_targets:
            w = np.asarray(pose.weights.get(k, mesh.morph_weights), dtype=np.float64)
            w_prev = np.asarray(before.weights.get(k, w), dtype=np.float64)
            self._write("weights", np.concatenate([w, w_prev]).astype(np.float32).tobytes()).bind_to_storage_buffer(4)
            gmesh.deltas.bind_to_storage_buffer(3)
        else:
            self.dummy.bind_to_storage_buffer(3)
            self.dummy.bind_to_storage_buffer(4)
        self.outputs[k].bind_to_storage_buffer(5)
        for name, value in uniforms.items():
            if name in cs._members:
                cs[name].value = value
        cs.run(group_x=(len(mesh.positions) + GROUP - 1) // GROUP)

    def release(self) -> None:
        for b in list(self.outputs.values()) + [self.palette, self.weights, self.dummy]:
            b.release()
        self.outputs.clear()
