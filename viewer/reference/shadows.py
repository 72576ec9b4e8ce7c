"""Ray-traced shadows: the reference for the shadow map, sharing no code with it.

From every pixel of the ray-cast G-buffer (viewer/reference/raycast.py), one shadow ray towards
the directional light (Embree, through trimesh): shadowed where it hits any triangle. The ray
starts a small distance out along the geometric side facing the light, scaled with the point's
distance from the camera (float32 Embree works relative to the scene's size), so that a surface
does not shadow itself.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy import ndimage

from viewer.reference.raycast import WorldMesh, raycast_gbuffer


def shadow_rays(world: WorldMesh, origins: np.ndarray, to_light: np.ndarray) -> np.ndarray:
    """(N,) bool: whether a ray from each origin towards the light hits anything."""
    if not len(origins):
        return np.zeros(0, bool)
    intersector = trimesh.ray.ray_pyembree.RayMeshIntersector(world.mesh) if trimesh.ray.has_embree else world.mesh.ray
    dirs = np.broadcast_to(to_light, origins.shape)
    return np.asarray(intersector.intersects_any(origins, dirs), dtype=bool)


def reference_shadows(scene, camera, size, direction, pose=None, world: WorldMesh | None = None) -> dict:
    """{"lit": (H, W) bool (True where the light reaches), "receiver": (H, W) bool (covered and
    facing the light: where a shadow can show), "hit", "position", "normal", "depth"} for the
    directional light travelling along `direction`."""
    world = world or WorldMesh.of(scene, pose)
    g = raycast_gbuffer(scene, camera, size, world)
    to_light = -np.asarray(direction, np.float64)
    to_light /= np.linalg.norm(to_light)
    hit = g["hit"]
    n = g["normal"][hit]
    p = g["position"][hit]
    facing = n @ to_light > 0.0
    scale = np.maximum(np.abs(g["depth"][hit]), 1e-30)
    # Start out along the face's side towards the light: its face normal, flipped if needed.
    face_n = world.mesh.face_normals[g["triangle"][hit]]
    side = np.where((face_n @ to_light)[:, None] >= 0.0, face_n, -face_n)
    eps = 2e-4 * scale + 1e-6 * float(np.max(np.abs(p))) if len(p) else 0.0
    origins = p + side * np.asarray(eps)[..., None] + to_light * np.asarray(eps)[..., None]
    blocked = np.zeros(len(p), bool)
    blocked[facing] = shadow_rays(world, origins[facing], to_light)
    lit = np.zeros(hit.shape, bool)
    lit[hit] = facing & ~blocked
    receiver = np.zeros(hit.shape, bool)
    receiver[hit] = facing
    return {**g, "lit": lit, "receiver": receiver}


def shadow_edges(lit: np.ndarray, receiver: np.ndarray, distance: int = 2) -> np.ndarray:
    """Receiver pixels within `distance` px of a change of the reference's shadow state (or of a
    receiver's boundary, where a surface turns away from the light)."""
    state = np.where(receiver, lit.astype(np.int8), -1)
    change = np.zeros(lit.shape, bool)
    change[:, 1:] |= state[:, 1:] != state[:, :-1]
    change[:, :-1] |= state[:, 1:] != state[:, :-1]
    change[1:] |= state[1:] != state[:-1]
    change[:-1] |= state[1:] != state[:-1]
    return receiver & ndimage.binary_dilation(change, iterations=distance)


def compare(visibility: np.ndarray, reference: dict, depth: np.ndarray | None = None, depth_tolerance: float = 0.01) -> dict:
    """Share of receiver pixels whose shadow state (visibility > 0.5) differs from the ray-traced
    one, at least 2 px from a reference shadow edge ("interior") and near one ("edges"). Pixels
    where the rasterised G-buffer sees another surface than the ray caster (depth differs by more
    than depth_tolerance x depth) are left out: that is the G-buffer's test, not this one's."""
    lit_ref, receiver = reference["lit"], reference["receiver"]
    same = receiver.copy()
    if depth is not None:
        ref_depth = np.where(reference["hit"], reference["depth"], 0.0)
        same &= np.abs(depth - ref_depth) <= depth_tolerance * np.maximum(ref_depth, 1e-30)
    edges = shadow_edges(lit_ref, receiver) & same
    inner = same & ~edges
    wrong = (visibility > 0.5) != lit_ref
    return {"wrong_interior": float(wrong[inner].mean()) if inner.any() else 0.0,
            "wrong_edges": float(wrong[edges].mean()) if edges.any() else 0.0,
            "interior_pixels": int(inner.sum()), "edge_pixels": int(edges.sum()),
            "wrong_lit_interior": float((wrong & lit_ref)[inner].sum() / max(int(inner.sum()), 1)),
            "wrong_shadowed_interior": float((wrong & ~lit_ref)[inner].sum() / max(int(inner.sum()), 1))}
