"""Image-based lighting, the CPU half: what is computed once per environment or once per process.

- `dfg_table`: the split-sum BRDF table (Karis 2013) of the BRDF in shaders/common/brdf.glsl
  (GGX, height-correlated Smith, Schlick): for (n.v, roughness), the scale A and bias B with
  which F0 * A + B is the directional albedo of the specular lobe. A + B is the lobe's energy
  for F0 = 1, which the multiple-scattering compensation (Fdez-Aguera 2019, as Filament does)
  uses so that a white furnace returns exactly 1.
The specular prefilter and the irradiance map are made on the GPU (shaders/ibl_prefilter.comp,
shaders/ibl_irradiance.comp; passes/environment.py). Nine SH coefficients were the irradiance
first: on llvmpipe their 27 multiply-adds of uniforms cost more per pixel (about 6 ms at 1280x720)
than one bilinear fetch of a 32 x 32 map, which is also exact where SH9 rings.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


MIN_ROUGHNESS = 0.03  # as brdf.glsl: a perfect mirror is clamped to this
SPECULAR_SIZE = (512, 512)  # the octahedral prefiltered map's level 0 (roughness 0); level k is halved k times
DFG_SIZE = 32
DFG_SAMPLES = 1024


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
