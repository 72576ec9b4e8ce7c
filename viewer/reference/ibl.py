"""A float64 Monte Carlo reference for image-based lighting, sharing no code with the shaders or
with viewer/render/lighting/ibl.py.

For surface points (normal, view direction, base colour, metallic, roughness, occlusion), the
light reflected from an equirectangular environment, integrated directly:
- the single-scattering specular lobe of the glTF BRDF (GGX, height-correlated Smith, Schlick),
  by GGX importance sampling of the full-resolution environment with bilinear lookups: no split
  sum, no prefiltering, no N = V = R assumption;
- the irradiance by summing every texel of the environment against the clamped cosine: no
  spherical harmonics;
- the model's multiple-scattering and diffuse weights (Fdez-Aguera 2019, as the renderer
  documents) from the same samples' directional albedo, not from a table.
What the renderer approximates (SH9, the split sum, the prefiltered mips, the BRDF table's
resolution) is what the difference measures.

`parts["split_sum"]` is the split sum as published, computed exactly: the same specular albedo
times the environment prefiltered for the mirror direction (Karis 2013: the lobe taken with
N = V = R, weighted by n.l), everything else as in the reference. It has no map, table or lookup
to be wrong, so its distance from the full integral is the method's own. (The renderer's lookup
leans towards the lobe's dominant direction, which is no part of it, and can come closer.)
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from viewer.scene.environment import rotation_y, sample_bilinear, texel_directions, texel_solid_angles

MIN_ROUGHNESS = 0.03


def _frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    up = np.where(np.abs(n[:, 1:2]) < 0.999, [[0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]])
    t = np.cross(up, n)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return t, np.cross(n, t)


def irradiance(pixels: np.ndarray, normals: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """(K, 3) irradiance / pi at world normals, by summing every texel (environment axes)."""
    h, w = pixels.shape[:2]
    d = texel_directions(w, h).reshape(-1, 3)
    weight = np.broadcast_to(texel_solid_angles(w, h), (h, w)).reshape(-1)
    radiance = pixels.reshape(-1, 3).astype(np.float64) * weight[:, None]
    n_env = normals @ rotation.T
    out = np.empty((len(normals), 3))
    for start in range(0, len(normals), 16):
        cos = np.maximum(n_env[start:start + 16] @ d.T, 0.0)  # (k, texels)
        out[start:start + 16] = cos @ radiance / np.pi
    return out


def _sample_weight(n_dot_v, n_dot_l, v_dot_h, cos_h, a2):
    """(weight, clamped v.h) of GGX-sampled directions: f D V cos / pdf without the Fresnel
    term, pdf = D n.h / (4 v.h) (the D cancels); height-correlated Smith V; 0 below the horizon."""
    ok = (n_dot_l > 0) & (v_dot_h > 0)
    nl, vh = np.maximum(n_dot_l, 0), np.clip(v_dot_h, 0, 1)
    gv = nl * np.sqrt(n_dot_v ** 2 * (1 - a2) + a2)
    gl = n_dot_v * np.sqrt(nl ** 2 * (1 - a2) + a2)
    vis = np.where(gv + gl > 0, 0.5 / np.maximum(gv + gl, 1e-300), 0)
    return np.where(ok, vis * 4 * nl * vh / np.maximum(cos_h, 1e-300), 0.0), vh


@lru_cache(maxsize=1)
def _albedo_grid(size: int = 65, samples: int = 2048, seed: int = 1):
    """(A, B) of the GGX lobe's directional albedo on a (roughness, n.v) grid with nodes at 0 and
    1 (cell corners, not the renderer's texel centres), by random GGX sampling."""
    from scipy.interpolate import RegularGridInterpolator

    axis = np.linspace(0.0, 1.0, size)
    rough, nv = np.meshgrid(np.maximum(axis, MIN_ROUGHNESS), np.clip(axis, 1e-4, 1.0), indexing="ij")
    a2 = (rough ** 4).reshape(-1, 1)
    nvk = nv.reshape(-1, 1)
    rng = np.random.default_rng(seed)
    u1, u2 = rng.random(samples), rng.random(samples)
    cos_h = np.sqrt((1 - u1) / (1 + (a2 - 1) * u1))
    sin_h = np.sqrt(np.maximum(1 - cos_h ** 2, 0))
    vh = sin_h * np.cos(2 * np.pi * u2) * np.sqrt(1 - nvk ** 2) + cos_h * nvk  # v = (sqrt(1 - nv^2), 0, nv)
    nl = 2 * vh * cos_h - nvk
    weight, vh = _sample_weight(nvk, nl, vh, cos_h, a2)
    fc = (1 - vh) ** 5
    a_term = np.mean((1 - fc) * weight, axis=1).reshape(size, size)
    b_term = np.mean(fc * weight, axis=1).reshape(size, size)
    return (RegularGridInterpolator((axis, axis), a_term), RegularGridInterpolator((axis, axis), b_term))


def environment_weights(n_dot_v, roughness, f0, c_diff):
    """(K, 3) weights of a uniform environment's radiance: the model's total reflectance
    F_ss E_ss + F_ms E_ms + k_d (1 for white, with no gain), from the grid of the lobe's
    directional albedo above, not from the renderer's table."""
    nv = np.clip(np.asarray(n_dot_v, np.float64), 0.0, 1.0)
    rough = np.clip(np.asarray(roughness, np.float64), 0.0, 1.0)
    grid_a, grid_b = _albedo_grid()
    pts = np.stack([rough, nv], axis=-1)
    a_term, b_term = grid_a(pts)[:, None], grid_b(pts)[:, None]
    f0 = np.asarray(f0, np.float64)
    e_ss = a_term + b_term
    fss_ess = f0 * a_term + b_term
    f_avg = f0 + (1 - f0) / 21
    fms_ems = fss_ess * f_avg / (1 - (1 - e_ss) * f_avg) * (1 - e_ss)
    return fss_ess + fms_ems + np.asarray(c_diff, np.float64) * np.maximum(1 - fss_ess - fms_ems, 0)


def _half_vectors(axis, tangent, bitangent, cos_h, sin_h, phi) -> np.ndarray:
    """(S, 3) GGX-sampled half vectors about `axis`, from the samples' polar angles and azimuths."""
    return (tangent * (sin_h * np.cos(phi))[:, None] + bitangent * (sin_h * np.sin(phi))[:, None]
            + axis * cos_h[:, None])


def _prefiltered(pixels, direction, cos_h, sin_h, phi, rot) -> np.ndarray:
    """(3,) the environment around `direction` through the GGX lobe seen head-on (N = V = R),
    weighted by n.l: what the split sum's prefiltered map holds there, in float64. The samples'
    angles are the reference's own for the same roughness."""
    t, b = _frame(direction[None])
    h = _half_vectors(direction, t[0], b[0], cos_h, sin_h, phi)
    l = 2 * (h @ direction)[:, None] * h - direction
    weight = np.maximum(l @ direction, 0.0)
    return (sample_bilinear(pixels, l @ rot.T) * weight[:, None]).sum(axis=0) / max(weight.sum(), 1e-300)


def reflected_radiance(pixels: np.ndarray, normal, view, base_color, metallic, roughness, occlusion=None,
                       rotation_degrees: float = 0.0, samples: int = 4096, seed: int = 0, parts: dict | None = None) -> np.ndarray:
    """(K, 3) radiance towards `view` (unit, from the surface to the eye) of K surface points.
    `parts`, if given, receives the specular lobe's share ("specular", (K, 3)), the rest, and the
    published split sum computed exactly ("split_sum", (K, 3); see the module's text)."""
    n = np.asarray(normal, np.float64)
    v = np.asarray(view, np.float64)
    base = np.asarray(base_color, np.float64)
    metal = np.asarray(metallic, np.float64)
    rough = np.maximum(np.asarray(roughness, np.float64), MIN_ROUGHNESS)
    occ = np.ones(len(n)) if occlusion is None else np.asarray(occlusion, np.float64)
    rot = rotation_y(rotation_degrees)
    f0 = 0.04 * (1 - metal[:, None]) + base * metal[:, None]
    c_diff = base * (1 - metal[:, None])
    rng = np.random.default_rng(seed)
    t, b = _frame(n)
    out = np.empty((len(n), 3))
    lobe = np.empty((len(n), 3))
    split = np.empty((len(n), 3))
    for k in range(len(n)):
        a = rough[k] ** 2
        a2 = a * a
        u1, u2 = rng.random(samples), rng.random(samples)
        cos_h = np.sqrt((1 - u1) / (1 + (a2 - 1) * u1))
        sin_h = np.sqrt(np.maximum(1 - cos_h ** 2, 0))
        phi = 2 * np.pi * u2
        h = _half_vectors(n[k], t[k], b[k], cos_h, sin_h, phi)
        n_dot_v = float(np.clip(n[k] @ v[k], 1e-4, 1.0))
        v_dot_h = h @ v[k]
        l = 2 * v_dot_h[:, None] * h - v[k]
        weight, vh = _sample_weight(n_dot_v, l @ n[k], v_dot_h, cos_h, a2)
        fc = (1 - vh) ** 5
        fresnel = f0[k][None, :] + (1 - f0[k][None, :]) * fc[:, None]
        radiance = sample_bilinear(pixels, l @ rot.T)
        specular = np.mean((fresnel * weight[:, None]) * radiance, axis=0)
        e_ss = float(np.mean(weight))  # the lobe's energy for F0 = 1
        fss_ess = np.mean(fresnel * weight[:, None], axis=0)
        f_avg = f0[k] + (1 - f0[k]) / 21
        fms_ems = fss_ess * f_avg / (1 - (1 - e_ss) * f_avg) * (1 - e_ss)
        k_d = c_diff[k] * np.maximum(1 - fss_ess - fms_ems, 0)
        rest = (fms_ems + k_d) * irradiance(pixels, n[k:k + 1], rot)[0]
        out[k] = (specular + rest) * occ[k]
        lobe[k] = specular * occ[k]
        if parts is not None:
            mirror = 2 * (n[k] @ v[k]) * n[k] - v[k]
            mirror /= max(np.linalg.norm(mirror), 1e-300)
            split[k] = (_prefiltered(pixels, mirror, cos_h, sin_h, phi, rot) * fss_ess + rest) * occ[k]
    if parts is not None:
        parts["specular"] = lobe
        parts["rest"] = out - lobe
        parts["split_sum"] = split
    return out
