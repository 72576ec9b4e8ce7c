"""The sheen lobe's directional albedo E(cos theta_v, roughness), the table the shaders look up
(u_sheen_albedo, shaders/common/sheen.glsl) to scale the base under a sheen and to light the
sheen by the environment, and the lobe's visibility term, so that shading a light takes two
fetches where the extension's fitted Lambda costs three pow() and two exp() (on llvmpipe, a
fifth of the base's cost).

E is the integral over the hemisphere of the KHR_materials_sheen lobe (Charlie distribution,
the extension's visibility) times cos theta_l, for a white sheen colour: computed here in numpy
by a product Gauss-Legendre quadrature in (cos theta_l, phi), once per process (about 1.3 s, at the first frame with a sheen). Columns
are cos theta = i / (size - 1), so that the table's first and last texels are the grazing and
the normal view (the shader maps cos theta onto them); rows are roughness (j + 0.5) / size.
The visibility is stored as q = 1 / (1 + Lambda): Lambda itself grows as e^17 towards grazing
and interpolates badly, q is nearly linear there and bounded by 0 and 1, and the visibility is
q_v q_l / (q_v + q_l - q_v q_l) / (4 n.v n.l). The extension's fitted Lambda makes E exceed 1 at grazing views of
a smooth sheen (up to 11.7 in the table's grazing corner, cos theta 0 at roughness 1/64); the shaders clamp what the base keeps at 0. The float64 reference (viewer/reference/material_brdf.py) computes the same
integral its own way; tests/test_material_brdf.py compares the two, and q with the reference's Lambda.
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


def visibility_q(cos_theta, roughness) -> np.ndarray:
    """1 / (1 + Lambda(cos theta)) for the extension's Lambda, the roughness as given."""
    a = np.maximum(np.asarray(roughness, np.float64), 1e-4) ** 2
    return 1.0 / (1.0 + _lambda(np.asarray(cos_theta, np.float64), a))


def columns(size: int) -> np.ndarray:
    """cos theta of the table's columns: 0 and 1 at its ends."""
    return np.arange(size) / (size - 1.0)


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


def lambertian_scaling(table: np.ndarray, roughness: np.ndarray, order: int = ORDER) -> np.ndarray:
    """What a white Lambertian base keeps of a uniform environment under a white sheen, as one
    minus this: the cosine-weighted mean over light directions of max(E(v), E(l)) (the extension's
    scaling min(1 - c E(v), 1 - c E(l)) is 1 - c max(E(v), E(l)), linear in the sheen colour c).
    table: E by (roughness row, cos theta column); E(l) is computed at the quadrature's own nodes
    (interpolating the table there overestimated it near grazing, where E falls from 11.7 to 0.8
    within a column, by 2.5e-3)."""
    x, w = np.polynomial.legendre.leggauss(order)
    cos_l = 0.5 * (x + 1.0)
    e_l = sheen_albedo(np.broadcast_to(cos_l, (len(roughness), order)),
                       np.broadcast_to(np.asarray(roughness, np.float64)[:, None], (len(roughness), order)), order=24)
    # the cosine-weighted mean over the hemisphere: integral of 2 cos sin dtheta = integral of 2 mu dmu
    weights = 0.5 * w * 2.0 * cos_l
    return np.einsum("rvl,l->rv", np.maximum(table[:, :, None], e_l[:, None, :]), weights)


@lru_cache(maxsize=1)
def sheen_albedo_table(size: int = SIZE) -> np.ndarray:
    """(size, size, 4) float32: E, the Lambertian base's scaling term (lambertian_scaling), the
    visibility's q (visibility_q) and 0 (four channels: llvmpipe gathers 16-byte texels faster
    than 12-byte ones); row j is roughness (j + 0.5) / size, column i cos theta i / (size - 1)."""
    cos_v, rough = np.meshgrid(columns(size), (np.arange(size) + 0.5) / size)
    e = sheen_albedo(cos_v, rough)
    return np.stack([e, lambertian_scaling(e, rough[:, 0]), visibility_q(cos_v, rough), np.zeros_like(e)], axis=-1).astype(np.float32)
