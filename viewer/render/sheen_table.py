"""The sheen lobe's directional albedo E(cos theta_v, roughness), the table the shaders look up
(u_sheen_albedo, shaders/common/sheen.glsl) to scale the base under a sheen and to light the
sheen by the environment.

E is the integral over the hemisphere of the KHR_materials_sheen lobe (Charlie distribution,
the extension's visibility) times cos theta_l, for a white sheen colour: computed here in numpy
by a product Gauss-Legendre quadrature in (cos theta_l, phi), at texel centres ((i + 0.5) / size),
once per process (0.3 s). The extension's fitted Lambda makes E exceed 1 at grazing views of
a smooth sheen (up to 3.2 in the table's corner); the shaders clamp what the base keeps at 0. The float64 reference (viewer/reference/material_brdf.py) computes the same
integral its own way; a test compares the two.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

SIZE = 32
ORDER = 48  # Gauss-Legendre points per axis: the table agrees with the reference's own to 1e-3


def _charlie(n_dot_h: np.ndarray, a: np.ndarray) -> np.ndarray:
    inv = 1.0 / a
    return (2.0 + inv) * np.power(np.maximum(1.0 - n_dot_h * n_dot_h, 0.0), 0.5 * inv) / (2.0 * np.pi)


def _l(x: np.ndarray, a: np.ndarray) -> np.ndarray:
    t = (1.0 - a) ** 2
    p0, p1, p2 = 21.5473 + (25.3245 - 21.5473) * t, 3.82987 + (3.32435 - 3.82987) * t, 0.19823 + (0.16801 - 0.19823) * t
    p3, p4 = -1.97760 + (-1.27393 + 1.97760) * t, -4.32054 + (-4.85967 + 4.32054) * t
    return p0 / (1.0 + p1 * np.power(x, p2)) + p3 * x + p4


def _lambda(c: np.ndarray, a: np.ndarray) -> np.ndarray:
    c = np.clip(c, 0.0, 1.0)
    return np.where(c < 0.5, np.exp(_l(c, a)), np.exp(2.0 * _l(np.full_like(c, 0.5), a) - _l(1.0 - c, a)))


def sheen_albedo(cos_v, roughness, order: int = ORDER) -> np.ndarray:
    """E for view angles `cos_v` and sheen roughnesses (arrays of one shape; white sheen colour),
    the roughness as given (the shaders floor it before they look it up)."""
    cos_v = np.clip(np.asarray(cos_v, np.float64), 1e-4, 1.0)[..., None, None]
    a = np.maximum(np.asarray(roughness, np.float64), 1e-4)[..., None, None] ** 2
    x, w = np.polynomial.legendre.leggauss(order)
    cl, ph = np.meshgrid(0.5 * (x + 1.0), np.pi * (x + 1.0), indexing="ij")  # cos theta_l in (0, 1), phi in (0, 2 pi)
    weights = np.outer(0.5 * w, np.pi * w)
    sl = np.sqrt(1.0 - cl * cl)
    sin_v = np.sqrt(1.0 - cos_v * cos_v)
    # H = normalize(L + V) with V = (sin_v, 0, cos_v): only its z is needed.
    hx, hy, hz = sl * np.cos(ph) + sin_v, sl * np.sin(ph), cl + cos_v
    n_dot_h = hz / np.sqrt(hx * hx + hy * hy + hz * hz)
    vis = 1.0 / ((1.0 + _lambda(cos_v, a) + _lambda(cl, a)) * (4.0 * cos_v * cl))
    return np.sum(_charlie(n_dot_h, a) * vis * cl * weights, axis=(-2, -1))


def lambertian_scaling(table: np.ndarray, order: int = ORDER) -> np.ndarray:
    """What a white Lambertian base keeps of a uniform environment under a white sheen, as one
    minus this: the cosine-weighted mean over light directions of max(E(v), E(l)) (the extension's
    scaling min(1 - c E(v), 1 - c E(l)) is 1 - c max(E(v), E(l)), linear in the sheen colour c).
    table: E by (roughness row, cos theta column) at texel centres."""
    size = table.shape[1]
    centres = (np.arange(size) + 0.5) / size
    x, w = np.polynomial.legendre.leggauss(order)
    cos_l = 0.5 * (x + 1.0)
    e_l = np.stack([np.interp(cos_l, centres, row) for row in table])  # (roughness, light)
    # the cosine-weighted mean over the hemisphere: integral of 2 cos sin dtheta = integral of 2 mu dmu
    weights = 0.5 * w * 2.0 * cos_l
    return np.einsum("rvl,l->rv", np.maximum(table[:, :, None], e_l[:, None, :]), weights)


@lru_cache(maxsize=1)
def sheen_albedo_table(size: int = SIZE) -> np.ndarray:
    """(size, size, 2) float32: E and the Lambertian base's scaling term (lambertian_scaling); row
    j is roughness (j + 0.5) / size, column i cos theta (i + 0.5) / size."""
    centres = (np.arange(size) + 0.5) / size
    cos_v, rough = np.meshgrid(centres, centres)
    e = sheen_albedo(cos_v, rough)
    return np.stack([e, lambertian_scaling(e)], axis=-1).astype(np.float32)
