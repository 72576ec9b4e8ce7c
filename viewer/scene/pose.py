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
    matrices: tuple  # per scene instance: (4, 4) float64, mesh-local -> world
    joints: dict = field(default_factory=dict)  # skin index -> (J, 4, 4) joint matrices (none yet)
    weights: dict = field(default_factory=dict)  # instance index -> morph target weights (none yet)

    def local_positions(self, scene, instance: int) -> np.ndarray:
        """(N, 3) positions of an instance's mesh in its own space, in this pose. Without skins
        or morph targets that is the mesh as stored."""
        return scene.meshes[scene.instances[instance].mesh].positions

    def world_positions(self, scene, instance: int) -> np.ndarray:
        """(N, 3) float64 world positions of an instance's vertices in this pose."""
        m = np.asarray(self.matrices[instance], dtype=np.float64)
        return self.local_positions(scene, instance).astype(np.float64) @ m[:3, :3].T + m[:3, 3]

    def same_as(self, other: "Pose | None") -> bool:
        """Whether `other` places and deforms every instance exactly as this pose does."""
        if other is None or len(other.matrices) != len(self.matrices):
            return False
        return (all(a is b or np.array_equal(a, b) for a, b in zip(self.matrices, other.matrices))
                and _same(self.joints, other.joints) and _same(self.weights, other.weights))


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
