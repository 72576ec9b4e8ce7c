"""What a skinned or morphed draw reads besides its vertices: joint palettes and morph weights
(shaders/common/skinning.glsl, shaders/common/morph.glsl).

Joint matrices are made camera-relative in float64 before they become float32, as model
matrices are, so that a character far from the origin keeps its precision. Each palette holds
this frame's joints and then the previous frame's, relative to this frame's camera, so that
the velocity target sees the skinned motion; morph weights likewise.
"""

from __future__ import annotations

import moderngl
import numpy as np

from viewer.scene.pose import Pose

PALETTE_BINDING, DELTAS_BINDING, WEIGHTS_BINDING = 5, 6, 7


def morph_delta_bytes(mesh) -> bytes:
    """A mesh's (T, N, 3, 3) deltas as the [target][vertex][position, normal, tangent] vec4s."""
    d = mesh.morph_deltas
    out = np.zeros(d.shape[:3] + (4,), np.float32)
    out[..., :3] = d
    return out.tobytes()


def relative_palette(joints: np.ndarray, camera_position: np.ndarray) -> np.ndarray:
    """(J, 4, 4) world joint matrices -> camera-relative, float64."""
    rel = np.array(joints, dtype=np.float64, copy=True)
    rel[:, :3, 3] -= camera_position  # translation(-camera) @ M, exactly, for affine M
    return rel


class DeformBuffers:
    """One palette buffer and one weights buffer, rewritten for each deformed draw."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.palette = ctx.buffer(reserve=64 * 2 * 16 * 4)
        self.weights = ctx.buffer(reserve=64 * 4)

    def _write(self, name: str, data: bytes) -> moderngl.Buffer:
        buf = getattr(self, name)
        if buf.size < len(data):
            buf.release()
            buf = self.ctx.buffer(reserve=max(len(data), buf.size * 2))
            setattr(self, name, buf)
        buf.write(data)
        return buf

    def bind(self, scene, instance: int, pose: Pose, previous: Pose | None, camera_position: np.ndarray,
             deltas: moderngl.Buffer | None) -> dict:
        """Bind what instance `instance` of `pose` deforms by (its skin's palette, its weights);
        returns the uniforms that go with them."""
        uniforms = {}
        inst = scene.instances[instance]
        mesh = scene.meshes[inst.mesh]
        before = previous if previous is not None else pose
        if mesh.skinned and inst.skin is not None:
            now = relative_palette(pose.joints[inst.skin], camera_position)
            prev = relative_palette(before.joints.get(inst.skin, pose.joints[inst.skin]), camera_position)
            # GLSL's mat4 is column-major: each (4, 4) math-order matrix goes in transposed.
            palette = np.concatenate([now, prev]).transpose(0, 2, 1).astype(np.float32)
            self._write("palette", palette.tobytes()).bind_to_storage_buffer(PALETTE_BINDING)
            uniforms["u_joint_count"] = len(now)
        if mesh.morph_targets and deltas is not None:
            w = np.asarray(pose.weights.get(instance, mesh.morph_weights), dtype=np.float64)
            w_prev = np.asarray(before.weights.get(instance, w), dtype=np.float64)
            self._write("weights", np.concatenate([w, w_prev]).astype(np.float32).tobytes()).bind_to_storage_buffer(WEIGHTS_BINDING)
            deltas.bind_to_storage_buffer(DELTAS_BINDING)
            uniforms.update(u_morph_targets=mesh.morph_targets, u_morph_vertices=len(mesh.positions))
        return uniforms

    def release(self) -> None:
        self.palette.release()
        self.weights.release()
