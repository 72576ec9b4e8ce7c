"""Image-based lighting, the CPU half: what is computed once per environment or once per process.

- `irradiance_sh9`: the environment's diffuse irradiance as 9 spherical-harmonic coefficients
  (Ramamoorthi and Hanrahan 2001), projected in float64 with each texel's solid angle and
  convolved with the clamped cosine. The shader evaluates them per pixel: no texture fetch.
- `dfg_table`: the split-sum BRDF table (Karis 2013) of the BRDF in shaders/common/brdf.glsl
  (GGX, height-correlated Smith, Schlick): for (n.v, roughness), the scale A and bias B with
  which F0 * A + B is the directional albedo of the specular lobe. A + B is the lobe's energy
  for F0 = 1, which the multiple-scattering compensation (Fdez-Aguera 2019, as Filament does)
  uses so that a white furnace returns exactly 1.
The specular prefilter runs on the GPU (shaders/ibl_prefilter.comp; passes/environment.py).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from viewer.scene.environment import texel_directions, texel_solid_angles

MIN_ROUGHNESS = 0.03  # as brdf.glsl: a perfect mirror is clamped to this
SPECULAR_SIZE = (512, 512)  # the octahedral prefiltered map's level 0 (roughness 0); level k is halved k times
DFG_SIZE = 32
DFG_SAMPLES = 1024
SH_BAND_SCALE = (np.pi, 2.0 * np.pi / 3.0, np.pi / 4.0)  # the cosine lobe's SH convolution per band


def sh9_basis(d: np.ndarray) -> np.ndarray:
    """(..., 9) real SH basis Y_00, Y_1-1, Y_10, Y_11, Y_2-2, Y_2-1, Y_20, Y_21, Y_22 at unit d."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([
        np.full_like(x, 0.282095),
        0.488603 * y, 0.488603 * z, 0.488603 * x,
        1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3.0 * z * z - 1.0), 1.092548 * x * z,
        0.546274 * (x * x - y * y),
    ], axis=-1)


def _downsample(pixels: np.ndarray, max_width: int = 512) -> np.ndarray:
    """Box-average to at most max_width (SH9 sees only the lowest frequencies); keeps the integral."""
    p = np.asarray(pixels, dtype=np.float64)
    while p.shape[1] > max_width and p.shape[0] % 2 == 0 and p.shape[1] % 2 == 0:
        p = p.reshape(p.shape[0] // 2, 2, p.shape[1] // 2, 2, 3).mean(axis=(1, 3))
    return p


def irradiance_sh9(pixels: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
    """(9, 3) coefficients c such that sum_i c_i Y_i(n) = irradiance(n) / pi (the radiance a white
    Lambertian surface with world normal n reflects). `rotation` (3, 3) takes world directions to
    the environment's axes (None: the same axes): the projection is made in world axes, so that
    the shader does not turn every normal."""
    p = _downsample(pixels)
    # A tiny map (a 1x1 environment is one texel at the horizon) is a poor quadrature of its own
    # integral: repeat its texels (nearest) to at least 128 x 64 so that a constant map projects
    # to a constant.
    p = np.repeat(np.repeat(p, -(-64 // p.shape[0]), axis=0), -(-128 // p.shape[1]), axis=1)
    h, w = p.shape[:2]
    weights = np.broadcast_to(texel_solid_angles(w, h), (h, w))
    dirs = texel_directions(w, h)  # environment axes
    if rotation is not None:
        dirs = dirs @ np.asarray(rotation, np.float64)  # env -> world is the transpose
    basis = sh9_basis(dirs)  # (h, w, 9)
    coeffs = np.einsum("hwi,hwc,hw->ic", basis, p, weights)
    band = np.array([SH_BAND_SCALE[0]] + [SH_BAND_SCALE[1]] * 3 + [SH_BAND_SCALE[2]] * 5)
    return coeffs * band[:, None] / np.pi


def hammersley(n: int) -> np.ndarray:
    """(n, 2) low-discrepancy points in [0, 1)^2."""
    i = np.arange(n, dtype=np.uint32)
    bits = i.copy()
    bits = ((bits << 16) | (bits >> 16)) & 0xFFFFFFFF
    bits = ((bits & 0x55555555) << 1) | ((bits & 0xAAAAAAAA) >> 1)
    bits = ((bits & 0x33333333) << 2) | ((bits & 0xCCCCCCCC) >> 2)
    bits = ((bits & 0x0F0F0F0F) << 4) | ((bits & 0xF0F0F0F0) >> 4)
    bits = ((bits & 0x00FF00FF) << 8) | ((bits & 0xFF00FF00) >> 8)
    return np.stack([(i + 0.5) / n, bits.astype(np.float64) / 2.0**32], axis=-1)


def v_smith_correlated(n_dot_v, n_dot_l, a):
    a2 = a * a
    gv = n_dot_l * np.sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2)
    gl = n_dot_v * np.sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2)
    s = gv + gl
    return np.where(s > 0.0, 0.5 / np.maximum(s, 1e-300), 0.0)


def specular_albedo(n_dot_v: float, roughness: float, samples: int = DFG_SAMPLES) -> tuple[float, float]:
    """(A, B) for one (n.v, perceptual roughness): GGX importance sampling, float64."""
    a = max(float(roughness), MIN_ROUGHNESS) ** 2
    nv = float(np.clip(n_dot_v, 1e-4, 1.0))
    xi = hammersley(samples)
    phi = 2.0 * np.pi * xi[:, 1]
    cos_h = np.sqrt((1.0 - xi[:, 0]) / (1.0 + (a * a - 1.0) * xi[:, 0]))
    sin_h = np.sqrt(1.0 - cos_h * cos_h)
    h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=-1)
    v = np.array([np.sqrt(1.0 - nv * nv), 0.0, nv])
    v_dot_h = h @ v
    l = 2.0 * v_dot_h[:, None] * h - v
    n_dot_l = l[:, 2]
    ok = n_dot_l > 0.0
    vh = np.clip(v_dot_h, 0.0, 1.0)
    weight = np.where(ok, v_smith_correlated(nv, np.maximum(n_dot_l, 0.0), a) * 4.0 * np.maximum(n_dot_l, 0.0)
                      * vh / np.maximum(cos_h, 1e-300), 0.0)
    fc = (1.0 - vh) ** 5
    return float(np.mean((1.0 - fc) * weight)), float(np.mean(fc * weight))


@lru_cache(maxsize=1)
def dfg_table(size: int = DFG_SIZE, samples: int = DFG_SAMPLES) -> np.ndarray:
    """(size, size, 2) float32: row = roughness, column = n.v, at texel centres (i + 0.5) / size."""
    centres = (np.arange(size) + 0.5) / size
    table = np.array([[specular_albedo(nv, r, samples) for nv in centres] for r in centres], dtype=np.float32)
    table.setflags(write=False)
    return table


def prefilter_levels(width: int, height: int) -> int:
    """Mip levels of the prefiltered specular map: down to 8 x 8 texels (roughness 1)."""
    return max(1, int(np.log2(min(width, height) // 8)) + 1)


def level_roughness(level: int, levels: int) -> float:
    """The perceptual roughness that prefiltered level `level` of `levels` holds: MIN_ROUGHNESS
    at level 0, 1 at the last, levels closer together at low roughness, where reflections are
    sharp and blending two levels shows most (the inverse of the shader's
    lod = (levels - 1) t (2 - t), t = (roughness - MIN_ROUGHNESS) / (1 - MIN_ROUGHNESS))."""
    if levels <= 1:
        return MIN_ROUGHNESS
    t = 1.0 - np.sqrt(max(1.0 - level / (levels - 1), 0.0))
    return float(MIN_ROUGHNESS + (1.0 - MIN_ROUGHNESS) * t)
