"""Light through a transmissive surface, traced in float64: the oracle for the renderer's
screen-space transmission (shaders/common/transmission.glsl), written from the extensions'
texts (KHR_materials_transmission, _volume, _ior), not from the shaders.

The scene is a glass mesh in front of an emitting backdrop (a textured rectangle, no lights, a
black environment), so that what the glass shows is only the light it lets through:

    L = left(n.v) * base colour * E[ L_backdrop along the transmitted ray ] * exp(-sigma * path)

- left: what the specular lobe leaves the diffuse at the view (1 - F_ss E_ss - F_ms E_ms), from
  the reference's own GGX albedo grid (viewer/reference/ibl.py), F0 from the ior, F90 = 1.
- Thin-walled (no volume): the ray goes straight through; a rough surface spreads it over the
  GGX reflection lobe mirrored through the surface (the extension's thin-walled BTDF), sampled.
- Volume: refracted by Snell's law at the entry (about a GGX-sampled microfacet normal where the
  surface is rough), traced to where it leaves the mesh (Embree through trimesh, the real
  geometry, not the thickness the file states), refracted out with the exit's own Fresnel loss
  (Schlick at the outgoing angle; the partly reflected light is not followed further, the
  totally reflected is, up to a few bounces), attenuated by Beer-Lambert over the real path. The
  entry's Fresnel is `left` above (the renderer's model has one interface: the second one's
  loss, 4 % head-on, is part of what the bench measures). Rough entries are averaged over
  visible-normal samples without a Fresnel or shadowing weight of their own.
- The backdrop's radiance: its sRGB texture decoded and filtered bilinearly, as GL samples it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

MAX_BOUNCES = 4  # total internal reflections followed inside a volume before the ray is dropped


@dataclass
class Backdrop:
    """An emitting rectangle corner + s * edge_u + t * edge_v (s, t in [0, 1]) whose radiance is
    `texture` (H, W, 4 uint8 sRGB, row 0 = top, t = 0 at the bottom) times `strength`."""

    corner: np.ndarray
    edge_u: np.ndarray
    edge_v: np.ndarray
    texture: np.ndarray
    strength: float = 1.0

    def radiance(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """(N, 3) radiance seen along each ray (0 where a ray misses the rectangle)."""
        normal = np.cross(self.edge_u, self.edge_v)
        denom = dirs @ normal
        ok = np.abs(denom) > 1e-12
        dist = ((self.corner - origins) @ normal) / np.where(ok, denom, 1.0)
        hit = origins + dirs * dist[:, None]
        rel = hit - self.corner
        s = rel @ self.edge_u / (self.edge_u @ self.edge_u)
        t = rel @ self.edge_v / (self.edge_v @ self.edge_v)
        inside = ok & (dist > 0) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
        out = np.zeros((len(dirs), 3))
        out[inside] = bilinear_srgb(self.texture, s[inside], t[inside]) * self.strength
        return out


def srgb_decode(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def bilinear_srgb(texture: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """GL's bilinear filter of an sRGB texture (decoded first, then filtered) at (s, t), texel
    centres at (i + 0.5) / size, edges clamped."""
    img = srgb_decode(np.flipud(texture[..., :3]) / 255.0)  # GL's row 0 is t = 0
    h, w = img.shape[:2]
    x, y = s * w - 0.5, t * h - 0.5
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    xa, xb = np.clip(x0, 0, w - 1), np.clip(x0 + 1, 0, w - 1)
    ya, yb = np.clip(y0, 0, h - 1), np.clip(y0 + 1, 0, h - 1)
    return ((img[ya, xa] * (1 - fx) + img[ya, xb] * fx) * (1 - fy) + (img[yb, xa] * (1 - fx) + img[yb, xb] * fx) * fy)


@dataclass
class Glass:
    mesh: trimesh.Trimesh  # world space, outward normals
    ior: float = 1.5
    roughness: float = 0.0
    base_color: tuple = (1.0, 1.0, 1.0)
    thin: bool = True  # no volume: thin-walled
    absorption: tuple = (0.0, 0.0, 0.0)  # Beer-Lambert per world unit
    flat: bool = False  # flat faces (a slab): each face's own normal, not the vertices' blend

    def __post_init__(self):
        self._cast = trimesh.ray.ray_pyembree.RayMeshIntersector(self.mesh) if trimesh.ray.has_embree else self.mesh.ray

    def first_hits(self, origins, dirs):
        """(ray index, location, face) of each ray's nearest hit."""
        tri, ray, loc = self._cast.intersects_id(origins, dirs, multiple_hits=False, return_locations=True)
        return ray, loc, tri

    def smooth_normal(self, faces, points):
        if self.flat:
            return self.mesh.face_normals[faces]
        corners = self.mesh.vertices[self.mesh.faces[faces]]
        bary = trimesh.triangles.points_to_barycentric(corners, points)
        n = np.einsum("fc,fcd->fd", bary, self.mesh.vertex_normals[self.mesh.faces[faces]])
        return n / np.linalg.norm(n, axis=1, keepdims=True)


def dielectric_left(n_dot_v, roughness, ior) -> np.ndarray:
    """What a dielectric's specular lobe (F0 from the ior, F90 = 1) leaves below it, with the
    multiple-scattering term: 1 - F_ss E_ss - F_ms E_ms, from the reference's albedo grid."""
    from viewer.reference.ibl import environment_weights

    f0 = ((ior - 1.0) / (ior + 1.0)) ** 2
    nv = np.atleast_1d(np.asarray(n_dot_v, np.float64))
    reflected = environment_weights(nv, np.full_like(nv, roughness), np.full(3, f0), np.zeros(3))
    return np.maximum(1.0 - reflected, 0.0)


def refract(d: np.ndarray, n: np.ndarray, eta: float):
    """Snell's law (GLSL's refract): d and n unit, n against d, eta = n_from / n_to. Returns
    (direction, ok); not ok where the light is totally reflected."""
    cos_i = -np.sum(d * n, axis=1)
    k = 1.0 - eta * eta * (1.0 - cos_i * cos_i)
    ok = k >= 0
    t = eta * d + (eta * cos_i - np.sqrt(np.maximum(k, 0)))[:, None] * n
    return t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300), ok


def _ggx_normals(n, v, roughness, rng):
    """Microfacet normals about each n, sampled from GGX's visible normals for view v (Heitz 2018)."""
    a = max(roughness * roughness, 1e-4)
    t = np.cross(n, np.where(np.abs(n[:, 2:3]) < 0.9, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    vl = np.stack([np.sum(v * t, 1), np.sum(v * b, 1), np.sum(v * n, 1)], 1)
    vh = np.stack([a * vl[:, 0], a * vl[:, 1], vl[:, 2]], 1)
    vh /= np.linalg.norm(vh, axis=1, keepdims=True)
    lensq = vh[:, 0] ** 2 + vh[:, 1] ** 2
    t1 = np.where(lensq[:, None] > 0, np.stack([-vh[:, 1], vh[:, 0], np.zeros(len(vh))], 1) / np.sqrt(np.maximum(lensq, 1e-300))[:, None],
                  [1.0, 0.0, 0.0])
    t2 = np.cross(vh, t1)
    u1, u2 = rng.random(len(n)), rng.random(len(n))
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    p1, p2 = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1 + vh[:, 2])
    p2 = (1 - s) * np.sqrt(np.maximum(1 - p1 * p1, 0)) + s * p2
    nh = p1[:, None] * t1 + p2[:, None] * t2 + np.sqrt(np.maximum(1 - p1 * p1 - p2 * p2, 0))[:, None] * vh
    m = np.stack([a * nh[:, 0], a * nh[:, 1], np.maximum(nh[:, 2], 1e-6)], 1)
    m /= np.linalg.norm(m, axis=1, keepdims=True)
    return m[:, :1] * t + m[:, 1:2] * b + m[:, 2:3] * n


def _through_volume(glass: Glass, points, dirs):
    """Trace refracted rays inside the mesh to where they leave it: (exit points, exit
    directions, path length inside, alive, the exit's Fresnel transmittance). A ray totally reflected at the wall goes round again,
    up to MAX_BOUNCES; one still inside then (or one that finds no wall) is dropped."""
    origin, d = points.copy(), dirs.copy()
    path = np.zeros(len(points))
    weight = np.ones(len(points))  # what the exit's Fresnel lets out
    alive = np.ones(len(points), bool)
    inside = np.ones(len(points), bool)
    f0 = ((glass.ior - 1.0) / (glass.ior + 1.0)) ** 2
    for _ in range(MAX_BOUNCES + 1):
        idx = np.nonzero(inside)[0]
        if len(idx) == 0:
            break
        ray, loc, face = glass.first_hits(origin[idx] + d[idx] * 1e-6, d[idx])
        lost = np.ones(len(idx), bool)
        lost[ray] = False
        alive[idx[lost]] = inside[idx[lost]] = False  # (a mesh that is not closed)
        k = idx[ray]
        path[k] += np.linalg.norm(loc - origin[k], axis=1)
        n_out = glass.smooth_normal(face, loc)
        t, ok = refract(d[k], -n_out, glass.ior)  # from inside (n = ior) to air
        origin[k] = loc
        d[k] = np.where(ok[:, None], t, d[k] - 2 * np.sum(d[k] * n_out, 1)[:, None] * n_out)
        cos_out = np.clip(np.sum(t * n_out, 1), 0.0, 1.0)
        weight[k[ok]] *= 1.0 - (f0 + (1.0 - f0) * (1.0 - cos_out[ok]) ** 5)
        inside[k[ok]] = False
    alive &= ~inside
    return origin, d, path, alive, weight


def transmitted_radiance(glass: Glass, backdrop: Backdrop, origins: np.ndarray, dirs: np.ndarray,
                         samples: int = 64, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(hit (N,) bool, radiance (N, 3)) along camera rays (origins, unit dirs): what the glass
    shows where a ray meets it first (a front face), from the backdrop behind it."""
    ray, loc, face = glass.first_hits(origins, dirs)
    n = glass.smooth_normal(face, loc)
    d = dirs[ray]
    front = np.sum(n * d, 1) < 0
    ray, loc, n, d = ray[front], loc[front], n[front], d[front]
    v = -d
    n_dot_v = np.clip(np.sum(n * v, 1), 1e-4, 1.0)
    left = dielectric_left(n_dot_v, glass.roughness, glass.ior)
    rng = np.random.default_rng(seed)
    count = 1 if glass.roughness == 0.0 else samples
    total = np.zeros((len(ray), 3))
    weight = np.zeros(len(ray))
    for _ in range(count):
        m = n if glass.roughness == 0.0 else _ggx_normals(n, v, glass.roughness, rng)
        if glass.thin:
            reflected = 2 * np.sum(v * m, 1)[:, None] * m - v  # the reflection lobe's direction ...
            ok = np.sum(reflected * n, 1) > 0
            out = reflected - 2 * np.sum(reflected * n, 1)[:, None] * n  # ... mirrored through the surface
            radiance = backdrop.radiance(loc + out * 1e-6, out)
        else:
            inside, ok = refract(d, m, 1.0 / glass.ior)
            ok &= np.sum(inside * n, 1) < 0  # into the volume
            exit_p, exit_d, path, alive, let_out = _through_volume(glass, loc, inside)
            ok &= alive
            radiance = (backdrop.radiance(exit_p + exit_d * 1e-6, exit_d) * np.exp(-np.outer(path, np.minimum(glass.absorption, 1e300)))
                        * let_out[:, None])
        total += np.where(ok[:, None], radiance, 0.0)
        weight += ok
    mean = total / np.maximum(weight, 1)[:, None]
    hit = np.zeros(len(dirs), bool)
    hit[ray] = True
    out = np.zeros((len(dirs), 3))
    out[ray] = left * np.asarray(glass.base_color, np.float64) * mean
    return hit, out
