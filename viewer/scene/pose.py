"""The scene at one time, as a frame needs it: the pose.

A frame's geometry is the scene's meshes in a pose: where each instance is (its world matrix)
and, for the skinned and morphed meshes that glTF allows, how its vertices are deformed (joint
matrices and morph weights). Everything that draws or checks geometry takes a Pose: the G-buffer
and forward passes, the velocity target (this pose against the previous one), the transparency
sort, the ray-cast oracles and the CPU references. None of them reads rest positions itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class Pose:
    time: float
    matrices: tuple  # per scene instance: (4, 4) float64, mesh-local -> world (identity for a skinned one)
    joints: dict = field(default_factory=dict)  # skin index -> (J, 4, 4) world joint matrices, world(joint) @ IBM
    weights: dict = field(default_factory=dict)  # instance index -> (T,) morph target weights
    hidden: frozenset = frozenset()  # instance indices not drawn (KHR_node_visibility)
    materials: tuple | None = None  # the materials at this time where animation changes them (else the scene's)

    def material(self, scene, index: int):
        """Material `index` as this pose draws it."""
        return (self.materials or scene.materials)[index]

    def local_positions(self, scene, instance: int) -> np.ndarray:
        """(N, 3) positions of an instance's mesh in its own space, in this pose: the mesh as
        stored, plus its morph targets' deltas, then (for a skinned instance, whose matrix is the
        identity) moved by its joints into the world."""
        inst = scene.instances[instance]
        mesh = scene.meshes[inst.mesh]
        if not mesh.deforms:
            return mesh.positions
        p = self._morphed(mesh, instance, mesh.positions, 0)
        if inst.skin is not None and mesh.skinned:
            m = self.skin_matrices(scene, instance)
            p = np.einsum("nij,nj->ni", m[:, :3, :3], p) + m[:, :3, 3]
        return p

    def local_normals(self, scene, instance: int) -> np.ndarray:
        """(N, 3) unit normals of an instance's vertices in its own space, in this pose (a skinned
        normal moves by the inverse transpose of its blended joint matrix)."""
        inst = scene.instances[instance]
        mesh = scene.meshes[inst.mesh]
        if not mesh.deforms:
            return mesh.normals
        n = self._morphed(mesh, instance, mesh.normals, 1)
        if inst.skin is not None and mesh.skinned:
            a = self.skin_matrices(scene, instance)[:, :3, :3]
            cof = np.stack([np.cross(a[:, :, 1], a[:, :, 2]), np.cross(a[:, :, 2], a[:, :, 0]),
                            np.cross(a[:, :, 0], a[:, :, 1])], axis=2)  # det(A) A^-T
            n = np.einsum("nij,nj->ni", cof, n) * np.sign(np.linalg.det(a))[:, None]
        length = np.linalg.norm(n, axis=1, keepdims=True)
        return np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)

    def skin_matrices(self, scene, instance: int) -> np.ndarray:
        """(N, 4, 4) per-vertex blended joint matrices of a skinned instance."""
        inst = scene.instances[instance]
        mesh = scene.meshes[inst.mesh]
        palette = self.joints[inst.skin]
        return np.einsum("nk,nkij->nij", mesh.skin_weights.astype(np.float64), palette[mesh.joints.astype(np.int64)])

    def _morphed(self, mesh, instance: int, base: np.ndarray, part: int) -> np.ndarray:
        out = base.astype(np.float64)
        w = self.weights.get(instance)
        if w is not None and mesh.morph_targets:
            out = out + np.einsum("t,tnc->nc", np.asarray(w, dtype=np.float64), mesh.morph_deltas[:, :, part].astype(np.float64))
        return out

    def world_positions(self, scene, instance: int) -> np.ndarray:
        """(N, 3) float64 world positions of an instance's vertices in this pose."""
        m = np.asarray(self.matrices[instance], dtype=np.float64)
        return self.local_positions(scene, instance).astype(np.float64) @ m[:3, :3].T + m[:3, 3]

    def same_as(self, other: "Pose | None") -> bool:
        """Whether `other` places and deforms every instance exactly as this pose does."""
        if other is None or len(other.matrices) != len(self.matrices):
            return False
        return (all(a is b or np.array_equal(a, b) for a, b in zip(self.matrices, other.matrices))
                and _same(self.joints, other.joints) and _same(self.weights, other.weights) and self.hidden == other.hidden)


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
