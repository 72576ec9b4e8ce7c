"""Ray-traced ambient occlusion: the reference that the screen-space passes are measured against.

    AO(p) = 1 - (1/pi) * integral over the hemisphere around n of V(p, w) W(d/R) cos(theta) dw

with W(x) = 1 - x^2 and V = 1 where the ray from p in direction w hits geometry at d < R.
Object space: rays are cast against the scene's triangles with Embree (through trimesh), from
the visible points of the ray-cast G-buffer (viewer.reference.raycast), never from the
rasterised one. Directions are cosine-distributed and stratified (a k x k grid per pixel,
jittered with a seeded generator), so the estimate is  1 - mean(W(d_i / R) [d_i < R]).
Results are deterministic for a seed and cached on disk per scene, camera, size, R and sample
count.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from viewer.reference.raycast import WorldMesh, raycast_gbuffer
from viewer.scene.pose import Pose
from viewer.scene.model import Camera, Scene

CACHE_VERSION = 3
RAYS_PER_BATCH = 1 << 21


def falloff(x: np.ndarray) -> np.ndarray:
    """W(x) = 1 - x^2 on [0, 1], 0 beyond."""
    return np.clip(1.0 - x * x, 0.0, 1.0)


def cache_dir() -> Path:
    base = os.environ.get("VIEWER_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "deferred-viewer")
    return Path(base) / "ao_reference"


def scene_fingerprint(scene: Scene, pose: Pose) -> str:
    h = hashlib.sha1()
    for k, inst in enumerate(scene.instances):
        m = scene.meshes[inst.mesh]
        h.update(np.ascontiguousarray(pose.matrices[k], dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(pose.local_positions(scene, k)).tobytes())
        h.update(m.indices.tobytes())
        h.update(m.normals.tobytes())
    return h.hexdigest()


def _key(scene: Scene, pose: Pose, camera: Camera, size, radius: float, samples: int, seed: int) -> str:
    h = hashlib.sha1(f"v{CACHE_VERSION}|{scene_fingerprint(scene, pose)}|{size}|{radius!r}|{samples}|{seed}".encode())
    cam = (camera.position, camera.target, camera.up, camera.fov_y, camera.near, camera.far, camera.ortho_height,
           float(camera.orthographic)) + ((camera.shift,) if any(camera.shift) else ())  # old keys stay valid
    h.update(repr(tuple(tuple(map(float, c)) if isinstance(c, (tuple, list, np.ndarray)) else float(c) for c in cam)).encode())
    return h.hexdigest()[:24]


@dataclass
class ReferenceAO:
    ao: np.ndarray  # (H, W) float32, 1 = unoccluded, NaN where no geometry
    radius: float
    samples: int
    seconds: float
    cached: bool


def _basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents per normal (Frisvad / Duff et al. 2017, branchless ONB)."""
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    bt = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t, bt


def _stratified_cosine(count: int, samples: int, rng: np.random.Generator) -> np.ndarray:
    """(count, samples, 3) local cosine-weighted directions, z up, on a jittered k x k grid."""
    k = int(np.ceil(np.sqrt(samples)))
    cells = np.stack(np.meshgrid(np.arange(k), np.arange(k), indexing="ij"), axis=-1).reshape(-1, 2)[:samples]
    u = (cells[None, :, :] + rng.random((count, samples, 2))) / k
    r = np.sqrt(u[..., 0])
    phi = 2.0 * np.pi * u[..., 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(0.0, 1.0 - u[..., 0]))], axis=-1)


def occlusion_at(world: WorldMesh, p: np.ndarray, n: np.ndarray, radius: float, samples: int, rng: np.random.Generator,
                 progress: str | None = None) -> np.ndarray:
    """AO (the module docstring's estimate) at world points `p` with unit normals `n`, (K,) float64."""
    values = np.empty(len(p), dtype=np.float64)
    # Unscaled, so that the distances Embree takes (tfar = R) and returns are world distances;
    # trimesh's wrapper still moves the origin to the mesh's corner, which keeps float32 precise.
    intersector = trimesh.ray.ray_pyembree.RayMeshIntersector(world.mesh, scale_to_box=False)
    scale = float(np.abs(world.mesh.vertices).max()) if len(world.mesh.vertices) else 1.0
    eps = max(1e-4 * radius, 1e-6 * scale)
    t_axis, b_axis = _basis(n)
    per_batch = max(1, RAYS_PER_BATCH // samples)
    batches = range(0, len(p), per_batch)
    if progress:
        try:
            from tqdm import tqdm

            batches = tqdm(batches, desc=progress, unit="batch", leave=False, disable=len(p) * samples < 4_000_000)
        except ImportError:
            pass
    for start in batches:
        sl = slice(start, start + per_batch)
        m = len(p[sl])
        local = _stratified_cosine(m, samples, rng)
        dirs = (local[..., 0:1] * t_axis[sl, None] + local[..., 1:2] * b_axis[sl, None] + local[..., 2:3] * n[sl, None])
        origins = np.broadcast_to((p[sl] + n[sl] * eps)[:, None, :], dirs.shape)
        res = intersector._scene.run(origins.reshape(-1, 3).astype(np.float32), dirs.reshape(-1, 3).astype(np.float32),
                                     dists=np.full(m * samples, radius, np.float32), output=1)
        d = np.where(res["primID"] >= 0, res["tfar"], np.inf).reshape(m, samples)
        values[sl] = 1.0 - falloff(d / radius).mean(axis=1)
    return values


def reference_ao(scene: Scene, camera: Camera, size: tuple[int, int], radius: float, samples: int = 256, seed: int = 0,
                 use_cache: bool = True, progress: bool = True, pose: Pose | None = None) -> ReferenceAO:
    """The ray-traced AO for every pixel the camera sees (see the module docstring), with the
    scene in `pose` (default: scene.pose(0))."""
    import time

    pose = pose or scene.pose(0.0)
    key = _key(scene, pose, camera, tuple(size), float(radius), int(samples), int(seed))
    path = cache_dir() / f"{key}.npy"
    if use_cache and path.exists():
        return ReferenceAO(np.load(path), float(radius), int(samples), 0.0, True)
    t0 = time.perf_counter()
    world = WorldMesh.of(scene, pose)
    g = raycast_gbuffer(scene, camera, size, world)
    hit = g["hit"]
    p = g["position"][hit]
    n = g["normal"][hit]
    ao = np.full(hit.shape, np.nan, dtype=np.float32)
    values = np.empty(len(p), dtype=np.float64)
    rng = np.random.default_rng(seed)
    values[:] = occlusion_at(world, p, n, radius, samples, rng, f"reference AO ({samples} rays/px)" if progress else None)
    ao[hit] = values
    seconds = time.perf_counter() - t0
    if use_cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f"{path.stem}.{os.getpid()}.partial.npy")
        np.save(partial, ao)
        os.replace(partial, path)  # whole or not at all: two test workers may compute one key at once
    return ReferenceAO(ao, float(radius), int(samples), seconds, False)
