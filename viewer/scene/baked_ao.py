"""Object-space AO, baked once per still scene into a lightmap (ssao.baked; issue 16).

What screen-space AO cannot see (occluders behind the first depth layer or off screen) the
scene's own triangles can. At load, every instance is unwrapped into one UV atlas (xatlas), each
texel's world position and normal are rasterised from its triangle, and its AO is ray-traced with
Embree: the AO the reference defines (viewer/reference/ao.py: W(d/R) = 1 - (d/R)^2 over the
cosine-weighted hemisphere, the same radius R as SSAO), estimated here on its own, independently
of the reference's code (the layers keep the renderer and its oracles apart): a golden-angle
spiral of cosine-weighted directions, rotated at random per texel. Texels outside every chart take their nearest chart's value, so that
bilinear filtering at a chart's border reads no garbage. The result is cached on disk (beside the
reference AO, `$VIEWER_CACHE`), keyed by the scene's geometry, R, the sample count and the texel
size; the pass viewer/render/passes/baked_ao.py draws it where the G-buffer shows those surfaces.

Its cost is load time (`seconds`; none when cached), not frame time. Only scenes whose meshes
never move are baked: an animated scene keeps screen-space AO.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass

import numpy as np

from viewer.scene.model import Scene

VERSION = 1
SAMPLES = 64  # rays per texel
RAYS_PER_BATCH = 1 << 20
TEXELS_PER_RADIUS = 20.0  # default texel size R / 20 (ssao.baked_texels): contact shadows are sharper than R
MAX_TEXELS = 1 << 21  # the atlas is coarsened until its charts fit in about 2 M texels
DILATE = 4  # texels of chart border filled from inside


@dataclass
class BakedAO:
    lightmap: np.ndarray  # (H, W) float32, 1 = unoccluded; row 0 at v = 0 (GL's first row)
    vertex_map: list  # per instance: (V',) indices into its mesh's vertices (charts split vertices)
    indices: list  # per instance: (F, 3) uint32 into V'
    uvs: list  # per instance: (V', 2) float32 lightmap coordinates in [0, 1]
    radius: float
    samples: int
    seconds: float  # to bake (0 when read from the cache)
    cached: bool
    texels: int  # texels inside charts (each traced with `samples` rays)

    @property
    def triangles(self) -> int:
        return int(sum(len(i) for i in self.indices))


def bakeable(scene: Scene) -> bool:
    """Whether the scene can be baked: it has triangles, none of its meshes ever moves, and none is
    skinned or morphed (the pass draws rest-pose vertices with the instance matrix)."""
    deformed = any(inst.skin is not None or scene.meshes[inst.mesh].morph_targets for inst in scene.instances)
    return scene.triangle_count > 0 and not scene.geometry_animated and not deformed


def cache_dir():
    """Where baked lightmaps are kept: $VIEWER_CACHE/baked, else ~/.cache/deferred-viewer/baked."""
    import os
    from pathlib import Path

    base = os.environ.get("VIEWER_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "deferred-viewer")
    return Path(base) / "baked"


def _fingerprint(scene: Scene) -> str:
    """The geometry that the bake depends on: every instance's placement, vertices and faces."""
    h = hashlib.sha1()
    pose = scene.pose(0.0)
    for k, inst in enumerate(scene.instances):
        mesh = scene.meshes[inst.mesh]
        blended = scene.materials[mesh.material].alpha_mode == "BLEND" or k in pose.hidden
        for a in (np.asarray(pose.matrices[k], np.float64), mesh.positions, mesh.normals, mesh.indices):
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(b"B" if blended else b"O")
    return h.hexdigest()


def _key(scene: Scene, radius: float, samples: int, texels: float) -> str:
    text = f"baked-ao v{VERSION}|{_fingerprint(scene)}|{radius!r}|{samples}|{texels!r}|{MAX_TEXELS}"
    return hashlib.sha1(text.encode()).hexdigest()[:24]


def bake(scene: Scene, radius: float, samples: int = 64, seed: int = 0, use_cache: bool = True,
         refresh: bool = False, texels_per_radius: float = TEXELS_PER_RADIUS) -> BakedAO:
    """The scene's baked AO (see the module docstring); from the cache when it holds it, unless
    `refresh` (bake again, to time it, and write the cache)."""
    path = cache_dir() / f"{_key(scene, float(radius), int(samples), float(texels_per_radius))}.npz"
    if use_cache and not refresh and path.exists():
        try:
            data = np.load(path)
            n = int(data["instances"])
            return BakedAO(data["lightmap"], [data[f"vmap{k}"] for k in range(n)], [data[f"idx{k}"] for k in range(n)],
                           [data[f"uv{k}"] for k in range(n)], float(radius), int(samples), 0.0, True, int(data["texels"]))
        except (OSError, ValueError, KeyError, EOFError):
            pass  # a cache file cut short (an interrupted bake): bake again and replace it
    t0 = time.perf_counter()
    world_positions, world_normals, faces = _world_instances(scene)
    vmaps, idxs, uvs, size = _atlas(world_positions, faces, radius, texels_per_radius)
    position, normal, covered = _rasterise(world_positions, world_normals, vmaps, idxs, uvs, size)
    lightmap = np.ones((size[1], size[0]), np.float32)
    if covered.any():
        lightmap[covered] = _trace(_occluders(scene), position[covered], normal[covered], float(radius), int(samples),
                                   np.random.default_rng(seed))
    lightmap = _dilate(lightmap, covered)
    result = BakedAO(lightmap, vmaps, idxs, uvs, float(radius), int(samples), time.perf_counter() - t0, False,
                     int(covered.sum()))
    if use_cache:
        import os

        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {"lightmap": lightmap, "instances": len(vmaps), "texels": result.texels}
        for k in range(len(vmaps)):
            arrays.update({f"vmap{k}": vmaps[k], f"idx{k}": idxs[k], f"uv{k}": uvs[k]})
        partial = path.with_name(f"{path.stem}.{os.getpid()}.partial.npz")
        np.savez(partial, **arrays)
        os.replace(partial, path)  # whole or not at all, also with two processes baking at once
    return result


def _occluders(scene: Scene):
    """Every triangle that can occlude (alpha-blended ones do not), in world space: (F, 3, 3) float64."""
    pose = scene.pose(0.0)
    tris = []
    for k, inst in enumerate(scene.instances):
        mesh = scene.meshes[inst.mesh]
        if mesh.triangle_count == 0 or scene.materials[mesh.material].alpha_mode == "BLEND" or k in pose.hidden:
            continue
        tris.append(pose.world_positions(scene, k)[mesh.indices.reshape(-1, 3).astype(np.int64)])
    return np.concatenate(tris) if tris else None


def _directions(samples: int) -> np.ndarray:
    """(S, 2) points of a golden-angle (Fibonacci) spiral in the unit square: u even in [0, 1)."""
    i = np.arange(samples) + 0.5
    return np.stack([i / samples, np.mod(i * 0.6180339887498949, 1.0)], axis=1)


def _trace(occluders, p: np.ndarray, n: np.ndarray, radius: float, samples: int, rng) -> np.ndarray:
    """AO at points p with unit normals n: 1 - mean over cosine-weighted rays of W(d / R)."""
    if occluders is None:
        return np.ones(len(p))
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    # Embree is float32: about the occluders' centre, a scene far from the origin stays precise.
    centre = 0.5 * (occluders.reshape(-1, 3).min(axis=0) + occluders.reshape(-1, 3).max(axis=0))
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, np.ascontiguousarray(occluders - centre, np.float32))
    eps = max(1e-4 * radius, 1e-6 * float(np.abs(occluders - centre).max()))
    # An orthonormal frame per normal (any tangent will do: the pattern is rotated at random).
    helper = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    t = np.cross(n, helper)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    base = _directions(samples)
    out = np.empty(len(p))
    per_batch = max(1, RAYS_PER_BATCH // samples)
    for start in range(0, len(p), per_batch):
        sl = slice(start, start + per_batch)
        m = len(p[sl])
        u = np.mod(base[None] + rng.random((m, 1, 2)), 1.0)  # Cranley-Patterson rotation per texel
        r, phi = np.sqrt(u[..., 0]), 2.0 * np.pi * u[..., 1]
        z = np.sqrt(np.maximum(1.0 - u[..., 0], 0.0))
        dirs = ((r * np.cos(phi))[..., None] * t[sl, None] + (r * np.sin(phi))[..., None] * b[sl, None]
                + z[..., None] * n[sl, None]).reshape(-1, 3)
        origins = np.repeat(p[sl] - centre + n[sl] * eps, samples, axis=0)
        res = scene.run(origins.astype(np.float32), dirs.astype(np.float32), dists=np.full(m * samples, radius, np.float32),
                        output=1)  # the nearest hit within R: distance tfar, triangle primID (-1: none)
        d = np.where(res["primID"] >= 0, res["tfar"], np.inf)
        x = d.reshape(m, samples) / radius
        out[sl] = 1.0 - np.clip(1.0 - x * x, 0.0, 1.0).mean(axis=1)
    return out


def _world_instances(scene: Scene):
    """Per instance: world positions and unit normals of its mesh's vertices (float64), faces."""
    pose = scene.pose(0.0)
    positions, normals, faces = [], [], []
    for k, inst in enumerate(scene.instances):
        mesh = scene.meshes[inst.mesh]
        m = np.asarray(pose.matrices[k], np.float64)
        positions.append(pose.world_positions(scene, k))
        n = mesh.normals.astype(np.float64) @ np.linalg.inv(m[:3, :3])
        normals.append(n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30))
        faces.append(mesh.indices.reshape(-1, 3).astype(np.uint32))
    return positions, normals, faces


def _atlas(positions, faces, radius: float, texels_per_radius: float):
    """One xatlas atlas over every instance, its texel R / texels_per_radius (coarser if needed)."""
    import xatlas

    area = sum(float(np.linalg.norm(np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]), axis=1).sum()) / 2
               for p, f in zip(positions, faces) if len(f))
    per_unit = texels_per_radius / max(radius, 1e-30)
    per_unit = min(per_unit, np.sqrt(MAX_TEXELS / max(area, 1e-30)))
    atlas = xatlas.Atlas()
    origin = np.concatenate([p for p in positions if len(p)]).mean(axis=0) if positions else np.zeros(3)
    for p, f in zip(positions, faces):
        atlas.add_mesh(np.ascontiguousarray((p - origin) * per_unit, np.float32), np.ascontiguousarray(f, np.uint32))
    options = xatlas.PackOptions()
    options.texels_per_unit = 1.0  # the positions are in texels already (precise far from the origin)
    options.padding = DILATE
    atlas.generate(pack_options=options)
    meshes = [atlas.get_mesh(k) for k in range(len(positions))]
    return ([m[0].astype(np.int64) for m in meshes], [m[1].astype(np.uint32) for m in meshes],
            [m[2].astype(np.float32) for m in meshes], (max(int(atlas.width), 1), max(int(atlas.height), 1)))


def _rasterise(positions, normals, vmaps, idxs, uvs, size):
    """World position and normal at every texel centre a triangle covers in the atlas."""
    w, h = size
    position = np.zeros((h, w, 3))
    normal = np.zeros((h, w, 3))
    covered = np.zeros((h, w), bool)
    for p, n, vmap, idx, uv in zip(positions, normals, vmaps, idxs, uvs):
        if not len(idx):
            continue
        t = (uv * np.array([w, h]))[idx]  # (F, 3, 2) texel coordinates of the corners
        lo = np.floor(t.min(axis=1) - 0.5).astype(np.int64)
        hi = np.ceil(t.max(axis=1) - 0.5).astype(np.int64)
        span = np.maximum(hi - lo + 1, 0)
        count = span[:, 0] * span[:, 1]
        tri = np.repeat(np.arange(len(idx)), count)
        local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        x = lo[tri, 0] + local % span[tri, 0]
        y = lo[tri, 1] + local // span[tri, 0]
        a, b, c = t[tri, 0], t[tri, 1], t[tri, 2]
        centre = np.stack([x + 0.5, y + 0.5], axis=1)
        den = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
        den = np.where(np.abs(den) < 1e-12, np.nan, den)
        l0 = ((b[:, 1] - c[:, 1]) * (centre[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (centre[:, 1] - c[:, 1])) / den
        l1 = ((c[:, 1] - a[:, 1]) * (centre[:, 0] - c[:, 0]) + (a[:, 0] - c[:, 0]) * (centre[:, 1] - c[:, 1])) / den
        l2 = 1.0 - l0 - l1
        inside = (l0 >= -1e-6) & (l1 >= -1e-6) & (l2 >= -1e-6) & (x >= 0) & (y >= 0) & (x < w) & (y < h)
        tri, x, y = tri[inside], x[inside], y[inside]
        bary = np.stack([l0[inside], l1[inside], l2[inside]], axis=1)
        corners = vmap[idx[tri]]  # (K, 3) mesh vertex indices
        position[y, x] = np.einsum("kc,kcd->kd", bary, p[corners])
        nn = np.einsum("kc,kcd->kd", bary, n[corners])
        normal[y, x] = nn / np.maximum(np.linalg.norm(nn, axis=1, keepdims=True), 1e-30)
        covered[y, x] = True
    return position, normal, covered


def _dilate(lightmap: np.ndarray, covered: np.ndarray) -> np.ndarray:
    """Texels outside the charts take the mean of their covered neighbours, DILATE rings out."""
    out, have = lightmap.copy(), covered.copy()
    for _ in range(DILATE):
        total = np.zeros_like(out)
        count = np.zeros_like(out)
        padded = np.pad(np.where(have, out, 0.0), 1)
        mask = np.pad(have.astype(np.float32), 1)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                total += padded[1 + dy:1 + dy + out.shape[0], 1 + dx:1 + dx + out.shape[1]]
                count += mask[1 + dy:1 + dy + out.shape[0], 1 + dx:1 + dx + out.shape[1]]
        grow = ~have & (count > 0)
        out[grow] = total[grow] / count[grow]
        have = have | grow
    return out.astype(np.float32)
