"""The ray-cast G-buffer: an oracle for the rasterised one, built without any renderer code.

One ray per pixel centre from the camera, intersected with the scene's triangles in world
space by Embree (through trimesh). Camera rays are built here from the camera's field of view
and basis, not from the renderer's matrices. Back faces of single-sided materials are skipped,
as back-face culling skips them in GL; double-sided back faces get their normal flipped.
Alpha-BLEND surfaces are not in the G-buffer (the transparent pass draws them later), so they
are not in the oracle either.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from viewer.scene.model import Camera, Scene
from viewer.scene.pose import Pose


@dataclass
class WorldMesh:
    """Every instance of a scene, in a pose, baked into one world-space triangle soup."""

    mesh: trimesh.Trimesh
    corner_normals: np.ndarray  # (F, 3, 3) world-space vertex normals per triangle corner
    double_sided: np.ndarray  # (F,) bool
    material: np.ndarray  # (F,) material index

    @classmethod
    def of(cls, scene: Scene, pose: Pose | None = None) -> "WorldMesh":
        """`pose`: the scene at a time (default: scene.pose(0), the time a render defaults to)."""
        pose = pose or scene.pose(0.0)
        verts, faces, normals, sided, mats = [], [], [], [], []
        base = 0
        for k, inst in enumerate(scene.instances):
            m = scene.meshes[inst.mesh]
            if m.triangle_count == 0 or scene.materials[m.material].alpha_mode == "BLEND" or k in pose.hidden:
                continue
            M = np.asarray(pose.matrices[k], dtype=np.float64)
            p = pose.world_positions(scene, k)
            nm = np.linalg.inv(M[:3, :3]).T
            n = m.normals.astype(np.float64) @ nm.T
            n /= np.linalg.norm(n, axis=1, keepdims=True)
            f = m.indices.astype(np.int64)
            if np.linalg.det(M[:3, :3]) < 0:
                f = f[:, ::-1]
            verts.append(p)
            faces.append(f + base)
            normals.append(n[f])
            mat = scene.materials[m.material]
            sided.append(np.full(len(f), mat.double_sided))
            mats.append(np.full(len(f), m.material))
            base += len(p)
        mesh = trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)
        return cls(mesh, np.concatenate(normals), np.concatenate(sided), np.concatenate(mats))


def camera_rays(camera: Camera, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(origin (3,), unit directions (H, W, 3)) through pixel centres, row 0 = top, of a
    perspective camera (an orthographic one: see camera_ray_bundle)."""
    origins, dirs = camera_ray_bundle(camera, size)
    return origins[0, 0], dirs


def camera_ray_bundle(camera: Camera, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(origins (H, W, 3), unit directions (H, W, 3)) through pixel centres, row 0 = top. A
    perspective camera's rays leave the eye; an orthographic camera's are parallel, leaving the
    plane through the eye at each pixel's place in the view volume."""
    w, h = size
    eye = np.asarray(camera.position, dtype=np.float64)
    forward = _forward(camera)
    right = np.cross(forward, np.asarray(camera.up, dtype=np.float64))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    sx = (np.arange(w) + 0.5) / w * 2.0 - 1.0 - camera.shift[0]  # the lens shift moves the image centre
    sy = 1.0 - (np.arange(h) + 0.5) / h * 2.0 - camera.shift[1]  # row 0 at the top
    gx, gy = np.meshgrid(sx, sy)
    if camera.orthographic:
        half_h = camera.ortho_height
        origins = eye + (gx[..., None] * half_h * w / h) * right + (gy[..., None] * half_h) * up
        return origins, np.broadcast_to(forward, origins.shape).copy()
    tan_y = np.tan(np.radians(camera.fov_y) / 2.0)
    tan_x = tan_y * w / h
    d = forward + (gx * tan_x)[..., None] * right + (gy * tan_y)[..., None] * up
    return np.broadcast_to(eye, d.shape).copy(), d / np.linalg.norm(d, axis=-1, keepdims=True)


def raycast_gbuffer(scene: Scene, camera: Camera, size: tuple[int, int], world: WorldMesh | None = None,
                    pose: Pose | None = None) -> dict:
    """position (H,W,3, NaN bg), normal (H,W,3, NaN bg), depth (H,W, +inf bg), hit (H,W) bool,
    triangle (H,W) int (-1 bg). Hits closer than the near plane or beyond far are discarded,
    as clipping discards them. The scene is in `pose` (default scene.pose(0)), or `world`."""
    world = world or WorldMesh.of(scene, pose)
    w, h = size
    origin_grid, dirs = camera_ray_bundle(camera, size)
    forward = _forward(camera)
    d = dirs.reshape(-1, 3)
    origins = origin_grid.reshape(-1, 3)
    eye = np.asarray(camera.position, dtype=np.float64)
    intersector = trimesh.ray.ray_pyembree.RayMeshIntersector(world.mesh) if trimesh.ray.has_embree else world.mesh.ray
    tri, ray, loc = intersector.intersects_id(origins, d, multiple_hits=True, return_locations=True, max_hits=16)
    n = len(d)
    best = np.full(n, np.inf)
    best_tri = np.full(n, -1, dtype=np.int64)
    best_loc = np.full((n, 3), np.nan)
    if len(tri):
        face_n = world.mesh.face_normals[tri]
        front = np.sum(face_n * d[ray], axis=1) < 0.0
        keep = front | world.double_sided[tri]
        view_depth = (loc - eye) @ forward  # along the view axis, from the eye's plane
        keep &= (view_depth >= camera.near) & (view_depth <= camera.far)
        tri, ray, loc, view_depth = tri[keep], ray[keep], loc[keep], view_depth[keep]
        order = np.lexsort((view_depth, ray))  # per ray, nearest first
        tri, ray, loc, view_depth = tri[order], ray[order], loc[order], view_depth[order]
        first = np.concatenate([[True], ray[1:] != ray[:-1]]) if len(ray) else np.zeros(0, bool)
        best[ray[first]] = view_depth[first]
        best_tri[ray[first]] = tri[first]
        best_loc[ray[first]] = loc[first]
    hit = best_tri >= 0
    normal = np.full((n, 3), np.nan)
    if hit.any():
        t = best_tri[hit]
        corners = world.mesh.vertices[world.mesh.faces[t]]
        # Embree works in float32; the hit point is recomputed in float64 as the ray's exact
        # intersection with the plane of the triangle it found, so that the oracle is more precise
        # than any G-buffer format it judges.
        plane_n = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        denom = np.einsum("ij,ij->i", d[hit], plane_n)
        ok = np.abs(denom) > 1e-300
        o = origins[hit]
        dist = np.einsum("ij,ij->i", corners[:, 0] - o, plane_n) / np.where(ok, denom, 1.0)
        exact = o + d[hit] * dist[:, None]
        loc_hit = np.where(ok[:, None], exact, best_loc[hit])
        best_loc[hit] = loc_hit
        best[hit] = (loc_hit - eye) @ forward
        bary = trimesh.triangles.points_to_barycentric(corners, best_loc[hit])
        nn = np.einsum("fc,fcd->fd", bary, world.corner_normals[t])
        nn /= np.linalg.norm(nn, axis=1, keepdims=True)
        back = np.sum(world.mesh.face_normals[t] * d[hit], axis=1) > 0.0
        nn[back] *= -1.0
        normal[hit] = nn
    return {
        "position": best_loc.reshape(h, w, 3),
        "normal": normal.reshape(h, w, 3),
        "depth": best.reshape(h, w),
        "hit": hit.reshape(h, w),
        "triangle": best_tri.reshape(h, w),
    }


def _forward(camera: Camera) -> np.ndarray:
    f = np.asarray(camera.target, dtype=np.float64) - np.asarray(camera.position, dtype=np.float64)
    return f / np.linalg.norm(f)


def interior(hit: np.ndarray, triangle: np.ndarray | None = None, depth: np.ndarray | None = None,
             depth_step: float = 0.01, grow: int = 1) -> np.ndarray:
    """Covered pixels away from silhouettes (`grow` px), where a pixel and its neighbours can see
    different surfaces. Given the oracle's triangle ids and depths, also away from seams between
    triangles where depth jumps by more than depth_step x depth: creases and overlaps."""
    from scipy import ndimage

    inner = hit & ~ndimage.binary_dilation(hit != ndimage.binary_erosion(hit), iterations=grow)
    if triangle is None:
        return inner
    seams = (np.diff(triangle, axis=0, prepend=triangle[:1]) != 0) | (np.diff(triangle, axis=1, prepend=triangle[:, :1]) != 0)
    d = np.where(hit, depth, 0.0)
    step = np.maximum(np.abs(np.diff(d, axis=0, prepend=d[:1])), np.abs(np.diff(d, axis=1, prepend=d[:, :1])))
    return inner & ~ndimage.binary_dilation(seams & (step > depth_step * d), iterations=1)
