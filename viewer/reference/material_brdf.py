"""A float64 CPU reference for the glTF material extensions, written from the Khronos
specifications (not from any shader): numpy only, vectorised over N surface points.

What each part implements (KhronosGroup/glTF, extensions/2.0/...):

- core: glTF 2.0 Appendix B, "Metal BRDF and Dielectric BRDF" (the full code at its end):
  material = mix(dielectric_brdf, metal_brdf, metallic), dielectric_brdf =
  mix(diffuse_brdf, specular_brdf, dielectric_fresnel), metal_brdf = metal_fresnel * specular_brdf,
  specular_brdf = V * D (Trowbridge-Reitz / GGX, height-correlated Smith), Schlick on |V.H|.
  This is the current Appendix B; viewer/reference/shading.py uses the older lerp form (one Fresnel
  F from f0 = lerp(0.04, baseColor, metallic), diffuse (1 - F) c_diff / pi). The two agree exactly at
  metallic 0 and 1; in between the diffuse differs by (1-m) m (F_metal - F_dielectric) baseColor / pi
  (tests/test_material_brdf.py checks that identity).
- KHR_materials_ior ("Implementation"): dielectric_f0 = ((ior - 1) / (ior + 1))^2; ior = 0 is the
  "specular-glossiness backwards compatibility mode": f0 = 1 (ior = infinity).
- KHR_materials_specular ("Implementation", "Interaction with other extensions"):
  dielectric_f0 = min(f0_ior * specularColor, 1) * specular, dielectric_f90 = specular,
  dielectric_brdf = F * specular_brdf + (1 - max_value(F)) * diffuse_brdf.
- KHR_materials_iridescence ("Iridescence BRDF", "Implementation Notes"): the metal Fresnel is
  mix(Schlick(baseColor), iridescent_fresnel(baseColor), iridescence); the dielectric one is
  mix(specular * Schlick(f0), iridescent_fresnel(specular * f0), iridescence), used through
  rgb_mix (base weighted by 1 - max component). iridescent_fresnel is the spec's approximation of
  Belcour & Barla 2017 (two Schlick interfaces, m <= 2 Airy terms, its Gaussian fit of the XYZ
  sensitivities, XYZ -> Rec.709).
- KHR_materials_anisotropy ("Anisotropy", "Implementation"): alpha_t = mix(alpha, 1, strength^2)
  along the direction, alpha_b = alpha across it; Burley's anisotropic GGX D and the
  height-correlated anisotropic Smith visibility of the spec's sample code (without its clamp of
  V to [0, 1], which is an implementation convenience, not part of the model).
- KHR_materials_sheen ("Implementation Notes"): Charlie distribution (Conty & Kulla 2017) with
  alpha_g = sheenRoughness^2, the "Charlie" visibility with the spec's fitted lambda (not the
  Ashikhmin alternative), F = 1, layered by albedo scaling in its full, reciprocal form
  min(1 - max3(sheenColor) E(N.V), 1 - max3(sheenColor) E(N.L)); E computed here by quadrature.
- KHR_materials_clearcoat ("Clearcoat", "Implementation"): coated = mix(material, clearcoat_brdf,
  clearcoat * (0.04 + 0.96 (1 - |V.Nc|)^5)), clearcoat_brdf = specular_brdf(clearcoatRoughness^2)
  about the clearcoat normal; clearcoat on top of sheen (sheen spec, "Sheen").
- KHR_materials_pbrSpecularGlossiness (Archived): c_diff = diffuse (1 - max(specular)), F0 = specular,
  alpha = (1 - glossiness)^2, through the BRDF that spec points to (per-channel (1 - F) c_diff / pi).
- KHR_materials_unlit: colour = baseColor, no light: brdf_cos is 0.

Readings chosen where the specifications leave room (each also said where it is used):
- cos(theta_1) of the iridescence Fresnel: the spec says "the viewing angle" without naming the
  normal; this reference uses the microfacet angle V.H (as every other Fresnel of Appendix B and
  the layers below it do), which keeps the BRDF reciprocal. iridescence_angle="NdotV" gives the
  per-pixel reading.
- the clearcoat lobe's cosine is max(Nc.L, 0) (its own normal); the layers below use max(N.L, 0).
- the clearcoat Fresnel uses |V.Nc| only (as the spec does, "Discussion"): the coated BRDF is not
  reciprocal, by the spec's own construction.
- the spec's sheen is not energy conserving at grazing view for sheenRoughness below ~0.27: its
  fitted Lambda undershoots the Charlie distribution's Smith Lambda for alpha_g < 0.1, and E(N.V)
  exceeds 1 (1.63 at N.V 0.02, roughness 0.1; up to 3.24 in the 32^2 table). E is kept as the
  spec defines it; brdf_cos clamps the albedo-scaling weight at 0 (no negative layer).
- roughness clamped to >= MIN_ROUGHNESS (as viewer/reference/shading.py); the same floor for the
  clearcoat roughness and the sheen roughness in brdf_cos (the sheen spec's default roughness 0 is a
  delta at grazing). charlie_d, sheen_visibility, sheen_albedo and sheen_albedo_table take the
  roughness as given.
- N.V clamped to >= 1e-4 as shading.py does; the Fresnel terms use the clamped |.| of the spec.
- ior = 0: f0 from the IOR is 1 and the dielectric Fresnel is Schlick from min(specularColor, 1)
  (with specularColor 1 it is 1 in every direction, as KHR_materials_ior requires; with a colour,
  it is what makes the specular spec's specular-glossiness conversion work).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from functools import lru_cache

import numpy as np

MIN_ROUGHNESS = 0.03
MIN_SHEEN_ROUGHNESS = 0.03
MIN_N_DOT_V = 1e-4
CLEARCOAT_F0 = 0.04  # KHR_materials_clearcoat: ior 1.5, not changed by KHR_materials_ior
OUTSIDE_IOR = 1.0

_VECTORS = ("base_color", "normal", "specular_color", "clearcoat_normal", "sheen_color", "anisotropy_direction")


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _normalize(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def _max3(c):
    return np.max(c, axis=-1)


def tangent_frame(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, B), unit and perpendicular to the unit normals n (..., 3), B = n x T."""
    up = np.where(np.abs(n[..., 1:2]) < 0.999, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])
    t = _normalize(np.cross(up, n))
    return t, np.cross(n, t)


@dataclass
class Surface:
    """N surface points in world space; (N,) or (N, 3) float64 arrays, unit vectors."""

    base_color: np.ndarray
    metallic: np.ndarray
    roughness: np.ndarray
    normal: np.ndarray
    specular_factor: np.ndarray
    specular_color: np.ndarray
    ior: np.ndarray
    clearcoat: np.ndarray
    clearcoat_roughness: np.ndarray
    clearcoat_normal: np.ndarray
    sheen_color: np.ndarray
    sheen_roughness: np.ndarray
    iridescence: np.ndarray
    iridescence_ior: np.ndarray
    iridescence_thickness: np.ndarray
    anisotropy: np.ndarray
    anisotropy_direction: np.ndarray
    unlit: np.ndarray
    # not a glTF field: the spec-gloss BRDF weights its diffuse per channel by (1 - F), which
    # KHR_materials_specular (1 - max(F)) cannot express for a coloured specular; see
    # from_specular_glossiness
    specular_glossiness: np.ndarray

    @classmethod
    def make(cls, n: int, **given) -> "Surface":
        """Every field not given at its neutral default: the glTF core defaults (base colour 1,
        metallic 1, roughness 1, normal +Z), specular 1 / colour 1, ior 1.5, clearcoat 0 (its
        normal the normal), sheen colour 0, iridescence 0 (ior 1.3, thickness 400 nm),
        anisotropy 0 (direction: a tangent of the normal), lit. Scalars and 3-vectors broadcast."""
        unknown = set(given) - {f.name for f in fields(cls)}
        if unknown:
            raise TypeError(f"unknown Surface fields: {sorted(unknown)}")

        def vec(name, default):
            v = np.asarray(given.get(name, default), np.float64)
            return np.array(np.broadcast_to(v, (n, 3)), np.float64)

        def sca(name, default, dtype=np.float64):
            return np.array(np.broadcast_to(np.asarray(given.get(name, default), dtype), (n,)), dtype)

        normal = _normalize(vec("normal", (0.0, 0.0, 1.0)))
        cc_normal = _normalize(vec("clearcoat_normal", normal))
        if "anisotropy_direction" in given:
            t = vec("anisotropy_direction", 0.0)
            t = _normalize(t - _dot(t, normal)[:, None] * normal)  # perpendicular to the normal
        else:
            t = tangent_frame(normal)[0]
        return cls(
            base_color=vec("base_color", 1.0), metallic=sca("metallic", 1.0), roughness=sca("roughness", 1.0),
            normal=normal, specular_factor=sca("specular_factor", 1.0), specular_color=vec("specular_color", 1.0),
            ior=sca("ior", 1.5), clearcoat=sca("clearcoat", 0.0), clearcoat_roughness=sca("clearcoat_roughness", 0.0),
            clearcoat_normal=cc_normal, sheen_color=vec("sheen_color", 0.0), sheen_roughness=sca("sheen_roughness", 0.0),
            iridescence=sca("iridescence", 0.0), iridescence_ior=sca("iridescence_ior", 1.3),
            iridescence_thickness=sca("iridescence_thickness", 400.0), anisotropy=sca("anisotropy", 0.0),
            anisotropy_direction=t, unlit=sca("unlit", False, bool),
            specular_glossiness=sca("specular_glossiness", False, bool))

    def __len__(self) -> int:
        return len(self.metallic)

    def take(self, index) -> "Surface":
        """The points at `index` (an index array: repeats allowed)."""
        return replace(self, **{f.name: getattr(self, f.name)[index] for f in fields(self)})


def unlit_color(s: Surface) -> np.ndarray:
    """KHR_materials_unlit, "Definition": color = baseColor (N, 3), for every point (meaningful
    where s.unlit)."""
    return s.base_color.copy()


# ---------------------------------------------------------------------------------------------
# IOR and Fresnel


def dielectric_f0(ior) -> np.ndarray:
    """KHR_materials_ior, "Implementation": ((ior - 1) / (ior + 1))^2; ior = 0 ("Specular-
    Glossiness Backwards Compatibility Mode": the effective IOR is +infinity) gives 1."""
    ior = np.asarray(ior, np.float64)
    zero = ior == 0
    safe = np.where(zero, 2.0, ior)
    return np.where(zero, 1.0, ((safe - OUTSIDE_IOR) / (safe + OUTSIDE_IOR)) ** 2)


def schlick(f0, f90, cos_theta):
    """Appendix B, "Fresnel": f0 + (f90 - f0) (1 - |cos|)^5, broadcasting f0/f90 (…, 3) against
    cos (…,)."""
    w = (1 - np.abs(np.asarray(cos_theta, np.float64))) ** 5
    return f0 + (f90 - f0) * np.asarray(w)[..., None]


# ---------------------------------------------------------------------------------------------
# GGX (Appendix B, "Specular BRDF"; KHR_materials_anisotropy)


def ggx_d(n_dot_h, t_dot_h, b_dot_h, alpha_t, alpha_b):
    """Burley's anisotropic Trowbridge-Reitz distribution (KHR_materials_anisotropy, "Anisotropy"):
    1 / (pi at ab ((h.t / at)^2 + (h.b / ab)^2 + (h.n)^2)^2); with at = ab it is Appendix B's D."""
    q = (t_dot_h / alpha_t) ** 2 + (b_dot_h / alpha_b) ** 2 + n_dot_h ** 2
    return 1.0 / (np.pi * alpha_t * alpha_b * q * q)


def ggx_visibility(n_dot_v, n_dot_l, t_dot_v, b_dot_v, t_dot_l, b_dot_l, alpha_t, alpha_b):
    """Height-correlated Smith visibility G / (4 |N.L| |N.V|), anisotropic form of the
    KHR_materials_anisotropy sample code (which reduces to Appendix B's at at = ab):
    0.5 / (N.L |(at T.V, ab B.V, N.V)| + N.V |(at T.L, ab B.L, N.L)|)."""
    gv = n_dot_l * np.sqrt((alpha_t * t_dot_v) ** 2 + (alpha_b * b_dot_v) ** 2 + n_dot_v ** 2)
    gl = n_dot_v * np.sqrt((alpha_t * t_dot_l) ** 2 + (alpha_b * b_dot_l) ** 2 + n_dot_l ** 2)
    s = gv + gl
    return np.where(s > 0, 0.5 / np.where(s > 0, s, 1.0), 0.0)


def _alphas(s: Surface):
    a = np.maximum(s.roughness, MIN_ROUGHNESS) ** 2
    k = s.anisotropy ** 2
    return a * (1 - k) + k, a  # alpha_t = mix(alpha, 1, strength^2), alpha_b = alpha


def _frame(s: Surface):
    n = s.normal
    t = s.anisotropy_direction
    return n, t, np.cross(n, t)  # B = N x T (the spec's cross(normal, T); its sign does not matter)


# ---------------------------------------------------------------------------------------------
# Sheen (KHR_materials_sheen, "Implementation Notes")


def charlie_d(n_dot_h, roughness):
    """"Charlie" sheen distribution: alpha_g = roughness^2, (2 + 1/alpha_g) sin(theta_h)^(1/alpha_g)
    / (2 pi), written with sin^2 as the spec does: pow(1 - NdotH^2, 0.5 / alpha_g)."""
    alpha_g = np.maximum(np.asarray(roughness, np.float64) ** 2, 1e-12)
    inv_r = 1.0 / alpha_g
    sin2h = np.clip(1.0 - np.asarray(n_dot_h, np.float64) ** 2, 0.0, 1.0)
    return (2.0 + inv_r) * sin2h ** (0.5 * inv_r) / (2.0 * np.pi)


def _sheen_l(x, alpha_g):
    t = (1.0 - alpha_g) ** 2
    a = 21.5473 * (1 - t) + 25.3245 * t
    b = 3.82987 * (1 - t) + 3.32435 * t
    c = 0.19823 * (1 - t) + 0.16801 * t
    d = -1.97760 * (1 - t) + -1.27393 * t
    e = -4.32054 * (1 - t) + -4.85967 * t
    return a / (1.0 + b * np.power(x, c)) + d * x + e


def sheen_lambda(cos_theta, roughness):
    """The spec's fitted Charlie Lambda: exp(l(cos)) below cos 0.5, exp(2 l(0.5) - l(1 - cos))
    above, with alpha_g = roughness^2."""
    alpha_g = np.asarray(roughness, np.float64) ** 2
    x = np.abs(np.asarray(cos_theta, np.float64))
    low = np.exp(_sheen_l(np.minimum(x, 0.5), alpha_g))
    high = np.exp(2.0 * _sheen_l(0.5, alpha_g) - _sheen_l(np.maximum(1.0 - x, 0.0), alpha_g))
    return np.where(x < 0.5, low, high)


def sheen_visibility(n_dot_v, n_dot_l, roughness):
    """The spec's sheen visibility, the "Charlie" one (Conty & Kulla 2017, with the spec's fitted
    lambda; not the Ashikhmin-Premoze alternative it also lists):
    1 / ((1 + Lambda(N.V) + Lambda(N.L)) 4 N.V N.L)."""
    nv = np.asarray(n_dot_v, np.float64)
    nl = np.asarray(n_dot_l, np.float64)
    den = (1.0 + sheen_lambda(nv, roughness) + sheen_lambda(nl, roughness)) * (4.0 * nv * nl)
    return np.where(den > 0, 1.0 / np.where(den > 0, den, 1.0), 0.0)


def sheen_visibility_ashikhmin(n_dot_v, n_dot_l):
    """The cheaper alternative the spec allows (Ashikhmin & Premoze 2007): 1 / (4 (N.L + N.V -
    N.L N.V)); not energy conserving with the albedo scaling, so not used by brdf_cos."""
    nv, nl = np.asarray(n_dot_v, np.float64), np.asarray(n_dot_l, np.float64)
    return 1.0 / (4.0 * (nl + nv - nl * nv))


def _panel_rule(edges, order):
    x, w = np.polynomial.legendre.leggauss(order)
    a, b = np.asarray(edges[:-1]), np.asarray(edges[1:])
    nodes = (a[:, None] + (b - a)[:, None] * (x[None, :] + 1) / 2).ravel()
    weights = ((b - a)[:, None] * w[None, :] / 2).ravel()
    return nodes, weights


@lru_cache(maxsize=4)
def _sheen_quadrature(fine: bool = False):
    """(cos_l nodes, phi nodes, weights) over the hemisphere, phi in [0, pi] (the integrand is
    even in phi when V lies in the xz plane), weights already doubled. cos_l gets geometric
    panels towards 0, where Lambda and the Charlie lobe are steep."""
    order = 12 if fine else 8
    edges = np.concatenate([[0.0], np.logspace(-7, -1, 13), np.linspace(0.1, 1.0, 19 if fine else 10)[1:]])
    x, wx = _panel_rule(edges, order)
    phi, wp = _panel_rule(np.linspace(0.0, np.pi, 5 if fine else 3), 20 if fine else 16)
    return x, phi, 2.0 * (wx[:, None] * wp[None, :]).ravel()


def sheen_albedo(cos_theta, sheen_roughness, fine: bool = False) -> np.ndarray:
    """E(cos_theta, sheenRoughness): the directional albedo of the sheen BRDF with sheenColor 1
    (F = 1), the integral over the hemisphere of charlie_d * sheen_visibility * N.L, by a
    deterministic product Gauss-Legendre rule in (N.L, phi); the N.L of the integrand cancels
    against the visibility's, so the integrand is D / ((1 + Lambda_v + Lambda_l) 4 N.V). Arrays
    broadcast; about 1e-5 from the `fine` rule."""
    mu, r = np.broadcast_arrays(np.asarray(cos_theta, np.float64), np.asarray(sheen_roughness, np.float64))
    shape = mu.shape
    mu = np.clip(mu.ravel(), MIN_N_DOT_V, 1.0)
    r = r.ravel()
    x, phi, w = _sheen_quadrature(fine)
    sl = np.sqrt(np.maximum(1 - x * x, 0.0))
    lx = (sl[:, None] * np.cos(phi)[None, :]).ravel()
    ly = (sl[:, None] * np.sin(phi)[None, :]).ravel()
    lz = np.repeat(x, len(phi))
    out = np.empty(len(mu))
    step = max(1, 400_000 // len(w))
    for i in range(0, len(mu), step):
        m, rr = mu[i:i + step, None], r[i:i + step, None]
        vx = np.sqrt(1 - m * m)
        hx, hy, hz = vx + lx[None, :], np.broadcast_to(ly, (len(m), len(ly))), m + lz[None, :]
        n_dot_h = hz / np.sqrt(hx * hx + hy * hy + hz * hz)
        lam = sheen_lambda(m, rr) + sheen_lambda(lz[None, :], rr)
        f = charlie_d(n_dot_h, rr) / ((1.0 + lam) * 4.0 * m)
        out[i:i + step] = f @ w
    return out.reshape(shape)


_CURVE_NODES = np.concatenate([np.logspace(-4, -1, 49), np.linspace(0.1, 1.0, 61)[1:]])


@lru_cache(maxsize=256)
def _sheen_curve(roughness: float) -> np.ndarray:
    return sheen_albedo(_CURVE_NODES, np.full(len(_CURVE_NODES), roughness))


def _sheen_albedo_lookup(mu, roughness):
    """E at (mu, roughness) rows, log E interpolated (cubic Hermite) in mu on a fine curve per
    distinct roughness (computed once by sheen_albedo)."""
    mu = np.clip(mu, _CURVE_NODES[0], 1.0)
    out = np.empty(len(mu))
    values, inverse = np.unique(roughness, return_inverse=True)
    for k, r in enumerate(values):
        sel = inverse.ravel() == k
        log_e = np.log(np.maximum(_sheen_curve(float(r)), 1e-300))  # E falls off exponentially
        out[sel] = np.exp(_hermite(mu[sel], _CURVE_NODES, log_e))
    return out


def _hermite(x, xp, fp):
    """Cubic Hermite interpolation of (xp, fp) at x, slopes from second-order differences."""
    dfdx = np.gradient(fp, xp, edge_order=2)
    k = np.clip(np.searchsorted(xp, x) - 1, 0, len(xp) - 2)
    h = xp[k + 1] - xp[k]
    t = (x - xp[k]) / h
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * fp[k] + (t3 - 2 * t2 + t) * h * dfdx[k]
            + (-2 * t3 + 3 * t2) * fp[k + 1] + (t3 - t2) * h * dfdx[k + 1])


@lru_cache(maxsize=8)
def _sheen_albedo_table(size: int) -> np.ndarray:
    c = (np.arange(size) + 0.5) / size
    cos_theta, rough = np.meshgrid(c, c, indexing="xy")  # [row j, column i] = (cos_i, rough_j)
    return sheen_albedo(cos_theta, rough).astype(np.float32)


def sheen_albedo_table(size: int = 32) -> np.ndarray:
    """(size, size) float32 E at texel centres: table[j, i] = E(cos = (i + 0.5)/size, sheenRoughness
    = (j + 0.5)/size), i.e. x (columns, texture u) is N.V and y (rows, texture v) the sheen
    roughness, the lookup the sheen spec describes ("x = VdotN and y = sheenRoughness"). No
    roughness floor is applied."""
    return _sheen_albedo_table(int(size)).copy()


# ---------------------------------------------------------------------------------------------
# Iridescence (KHR_materials_iridescence, "Iridescence Fresnel")

XYZ_TO_REC709 = np.array([  # the spec's GLSL mat3 is column-major: these are its rows
    [3.2404542, -1.5371385, -0.4985314],
    [-0.9692660, 1.8760108, 0.0415560],
    [0.0556434, -0.2040259, 1.0572252],
])


def eval_sensitivity(opd_nm, shift) -> np.ndarray:
    """The spec's evalSensitivity: the Fourier transform of the Gaussian fit of the CIE XYZ
    sensitivities at optical path difference `opd_nm` (N,) with phase shift (N, 3), normalised
    (/1.0685e-7) and turned into Rec.709 RGB (N, 3)."""
    phase = 2.0 * np.pi * np.asarray(opd_nm, np.float64)[..., None] * 1.0e-9
    shift = np.asarray(shift, np.float64)
    val = np.array([5.4856e-13, 4.4201e-13, 5.2481e-13])
    pos = np.array([1.6810e06, 1.7953e06, 2.2084e06])
    var = np.array([4.3278e09, 9.3046e09, 6.6121e09])
    xyz = val * np.sqrt(2.0 * np.pi * var) * np.cos(pos * phase + shift) * np.exp(-phase ** 2 * var)
    x_extra = 9.7470e-14 * np.sqrt(2.0 * np.pi * 4.5282e09) * np.cos(2.2399e06 * phase[..., 0] + shift[..., 0]) \
        * np.exp(-4.5282e09 * phase[..., 0] ** 2)
    xyz = xyz + np.stack([x_extra, np.zeros_like(x_extra), np.zeros_like(x_extra)], axis=-1)
    xyz = xyz / 1.0685e-7
    return xyz @ XYZ_TO_REC709.T


def _ior_to_f0(transmitted, incident):
    return ((transmitted - incident) / (transmitted + incident)) ** 2


def iridescence_fresnel(outside_ior, film_ior, thickness_nm, base_f0, cos_theta, sensitivity=eval_sensitivity):
    """(N, 3) the spec's thin-film Fresnel ("Iridescence Fresnel": material interfaces, phase
    shift, analytic spectral integration) at the angle cos_theta (N,), for a film of `film_ior`
    and thickness `thickness_nm` (nm) between `outside_ior` and a base of normal reflectance
    base_f0 (N, 3). `sensitivity` is the spectral term (the spec's evalSensitivity)."""
    n = len(np.atleast_1d(cos_theta))
    out_ior = np.broadcast_to(np.asarray(outside_ior, np.float64), (n,))
    eta2 = np.broadcast_to(np.asarray(film_ior, np.float64), (n,))
    d = np.broadcast_to(np.asarray(thickness_nm, np.float64), (n,))
    f0 = np.broadcast_to(np.asarray(base_f0, np.float64), (n, 3))
    cos1 = np.clip(np.abs(np.broadcast_to(np.asarray(cos_theta, np.float64), (n,))), 0.0, 1.0)
    # first interface (outside -> film)
    r0 = _ior_to_f0(eta2, out_ior)
    r12 = r0 + (1 - r0) * (1 - cos1) ** 5
    t121 = 1.0 - r12
    # refraction into the film (Snell), total internal reflection -> 1
    sin2_sq = (out_ior / eta2) ** 2 * (1 - cos1 ** 2)
    cos2_sq = 1.0 - sin2_sq
    tir = cos2_sq < 0
    cos2 = np.sqrt(np.maximum(cos2_sq, 0.0))
    # second interface (film -> base), base IOR from its F0 (extinction assumed 0)
    sqrt_f0 = np.sqrt(f0 + 0.0001)  # the spec's guard against 1.0
    base_ior = (1.0 + sqrt_f0) / (1.0 - sqrt_f0)
    r1 = _ior_to_f0(base_ior, eta2[:, None])
    r23 = r1 + (1 - r1) * ((1 - cos2) ** 5)[:, None]
    # phase shift
    opd = 2.0 * eta2 * d * cos2
    phi12 = np.where(eta2 < out_ior, np.pi, 0.0)
    phi21 = np.pi - phi12
    phi23 = np.where(base_ior < eta2[:, None], np.pi, 0.0)
    phi = phi21[:, None] + phi23
    # analytic spectral integration
    r123_sq = np.clip(r12[:, None] * r23, 1e-5, 0.9999)
    r123 = np.sqrt(r123_sq)
    rs = (t121 ** 2)[:, None] * r23 / (1.0 - r123_sq)
    intensity = r12[:, None] + rs
    cm = rs - t121[:, None]
    for m in (1, 2):
        cm = cm * r123
        intensity = intensity + cm * 2.0 * sensitivity(m * opd, m * phi)
    return np.where(tir[:, None], 1.0, np.maximum(intensity, 0.0))


# ---------------------------------------------------------------------------------------------
# The layered BRDF


def _geometry(s: Surface, V, L):
    n, t, b = _frame(s)
    h = _normalize(V + L)
    g = {"n": n, "t": t, "b": b, "h": h}
    nl_raw = _dot(n, L)
    g["lit"] = nl_raw > 0
    g["nl"] = np.maximum(nl_raw, 0.0)
    g["nv"] = np.clip(_dot(n, V), MIN_N_DOT_V, 1.0)
    g["nh"] = np.clip(_dot(n, h), 0.0, 1.0)
    g["vh"] = np.clip(_dot(V, h), 0.0, 1.0)
    return g


def _specular_lobe(s: Surface, V, L, g):
    at, ab = _alphas(s)
    t, b, h = g["t"], g["b"], g["h"]
    d = ggx_d(g["nh"], _dot(t, h), _dot(b, h), at, ab)
    vis = ggx_visibility(g["nv"], g["nl"], _dot(t, V), _dot(b, V), _dot(t, L), _dot(b, L), at, ab)
    return d * vis


def _fresnels(s: Surface, g, cos_irid):
    """(dielectric F (N, 3), metal F (N, 3))."""
    fw = (1 - g["vh"]) ** 5
    f0c = np.minimum(dielectric_f0(s.ior)[:, None] * s.specular_color, 1.0)
    spec = s.specular_factor[:, None]
    f_dielectric = spec * (f0c + (1 - f0c) * fw[:, None])  # f0 = f0c * specular, f90 = specular
    base = s.base_color
    f_metal = base + (1 - base) * fw[:, None]
    irid = s.iridescence > 0
    if irid.any():
        k = s.iridescence[irid][:, None]
        args = (OUTSIDE_IOR, s.iridescence_ior[irid], s.iridescence_thickness[irid])
        fi_d = iridescence_fresnel(*args, (spec * f0c)[irid], cos_irid[irid])
        fi_m = iridescence_fresnel(*args, base[irid], cos_irid[irid])
        f_dielectric[irid] = f_dielectric[irid] * (1 - k) + fi_d * k
        f_metal[irid] = f_metal[irid] * (1 - k) + fi_m * k
    return f_dielectric, f_metal


def brdf_cos(s: Surface, V, L, *, iridescence_angle: str = "VdotH", parts: dict | None = None) -> np.ndarray:
    """(N, 3) BRDF(V, L) * cos of the full layered material (see the module text), V and L (N, 3)
    unit, from the surface. `parts`, if given, receives "base" (metal/dielectric mix times N.L,
    before sheen and clearcoat), "sheen" and "clearcoat" (each as it enters the sum)."""
    V = np.asarray(V, np.float64)
    L = np.asarray(L, np.float64)
    g = _geometry(s, V, L)
    nl = g["nl"]
    spec_brdf = _specular_lobe(s, V, L, g)
    if iridescence_angle == "VdotH":
        cos_irid = g["vh"]
    elif iridescence_angle == "NdotV":
        cos_irid = g["nv"]
    else:
        raise ValueError(f"iridescence_angle is VdotH or NdotV, not {iridescence_angle!r}")
    f_d, f_m = _fresnels(s, g, cos_irid)
    diffuse = s.base_color / np.pi
    diffuse_weight = np.where(s.specular_glossiness[:, None], 1 - f_d, (1 - _max3(f_d))[:, None])
    dielectric = diffuse_weight * diffuse + f_d * spec_brdf[:, None]
    metal = f_m * spec_brdf[:, None]
    m = s.metallic[:, None]
    material = ((1 - m) * dielectric + m * metal) * nl[:, None]
    if parts is not None:
        parts["base"] = np.where(g["lit"][:, None], material, 0.0)

    # sheen: sheenColor * sheen_brdf + material * albedo scaling
    sheen_term = np.zeros_like(material)
    has_sheen = _max3(s.sheen_color) > 0
    if has_sheen.any():
        i = has_sheen
        r = np.maximum(s.sheen_roughness[i], MIN_SHEEN_ROUGHNESS)
        nv_i, nl_i = g["nv"][i], nl[i]
        sheen = charlie_d(g["nh"][i], r) * sheen_visibility(nv_i, nl_i, r)
        sheen_term[i] = s.sheen_color[i] * (sheen * nl_i)[:, None]
        c = _max3(s.sheen_color[i])
        scale = np.minimum(1 - c * _sheen_albedo_lookup(nv_i, r), 1 - c * _sheen_albedo_lookup(nl_i, r))
        scale = np.maximum(scale, 0.0)  # E > 1 happens (see sheen_albedo): no negative layer weight
        material[i] = material[i] * scale[:, None]
    material = material + sheen_term

    # clearcoat: mix(material, clearcoat_brdf, clearcoat * Fc(|V.Nc|))
    coat_term = np.zeros_like(material)
    has_coat = s.clearcoat > 0
    if has_coat.any():
        i = has_coat
        nc, h, Vi, Li = s.clearcoat_normal[i], g["h"][i], V[i], L[i]
        ncl = np.maximum(_dot(nc, Li), 0.0)
        ncv = np.clip(_dot(nc, Vi), MIN_N_DOT_V, 1.0)
        nch = np.clip(_dot(nc, h), 0.0, 1.0)
        a = np.maximum(s.clearcoat_roughness[i], MIN_ROUGHNESS) ** 2
        tc, bc = tangent_frame(nc)
        cc = ggx_d(nch, _dot(tc, h), _dot(bc, h), a, a) * ggx_visibility(
            ncv, ncl, _dot(tc, Vi), _dot(bc, Vi), _dot(tc, Li), _dot(bc, Li), a, a)
        weight = s.clearcoat[i] * (CLEARCOAT_F0 + (1 - CLEARCOAT_F0) * (1 - ncv) ** 5)
        material[i] = material[i] * (1 - weight)[:, None]
        coat_term[i] = np.where((_dot(nc, Li) > 0)[:, None], (weight * cc * ncl)[:, None], 0.0)

    base_lit = np.where(g["lit"][:, None], material, 0.0)
    if parts is not None:
        under_coat = np.where(has_coat, 1 - clearcoat_weight(s, V), 1.0)[:, None]
        parts["sheen"] = np.where(g["lit"][:, None], sheen_term, 0.0) * under_coat
        parts["clearcoat"] = coat_term
    out = base_lit + coat_term
    return np.where(s.unlit[:, None], 0.0, out)


def clearcoat_weight(s: Surface, V):
    ncv = np.clip(_dot(s.clearcoat_normal, V), MIN_N_DOT_V, 1.0)
    return s.clearcoat * (CLEARCOAT_F0 + (1 - CLEARCOAT_F0) * (1 - ncv) ** 5)


# ---------------------------------------------------------------------------------------------
# Specular-glossiness


def from_specular_glossiness(diffuse, specular, glossiness, normal) -> Surface:
    """KHR_materials_pbrSpecularGlossiness in the Surface fields: the KHR_materials_specular
    conversion (metallic 0, KHR_materials_ior ior = 0 so F0 = specularColor = specular,
    specular 1) with base colour c_diff = diffuse (1 - max(specular)) and roughness = 1 -
    glossiness (alpha = (1 - glossiness)^2).

    Not exactly expressible by the metallic-roughness fields alone: the spec-gloss BRDF weights
    the diffuse per channel by (1 - F), KHR_materials_specular by (1 - max(F)); they agree for a
    grey specular only. The returned Surface sets specular_glossiness, the separate path in
    brdf_cos that uses the per-channel weight (brdf_cos_specular_glossiness is the same BRDF
    written directly from the spec's equations)."""
    diffuse = np.asarray(diffuse, np.float64)
    specular = np.asarray(specular, np.float64)
    glossiness = np.asarray(glossiness, np.float64)
    n = len(glossiness)
    return Surface.make(n, base_color=diffuse * (1 - _max3(specular))[:, None], metallic=0.0,
                        roughness=1 - glossiness, normal=normal, specular_factor=1.0, specular_color=specular,
                        ior=0.0, specular_glossiness=True)


def brdf_cos_specular_glossiness(diffuse, specular, glossiness, N, V, L) -> np.ndarray:
    """(N, 3) the spec-gloss BRDF times N.L from its own equations: c_diff = diffuse (1 -
    max(specular)), F0 = specular, alpha = (1 - glossiness)^2 (roughness floor MIN_ROUGHNESS),
    F = F0 + (1 - F0)(1 - V.H)^5, f = (1 - F) c_diff / pi + F D Vis."""
    diffuse, specular = np.asarray(diffuse, np.float64), np.asarray(specular, np.float64)
    N, V, L = (np.asarray(x, np.float64) for x in (N, V, L))
    n_dot_l = _dot(N, L)
    lit = n_dot_l > 0
    nl = np.maximum(n_dot_l, 0.0)
    nv = np.clip(_dot(N, V), MIN_N_DOT_V, 1.0)
    H = _normalize(V + L)
    nh = np.clip(_dot(N, H), 0.0, 1.0)
    vh = np.clip(_dot(V, H), 0.0, 1.0)
    a2 = np.maximum(1 - np.asarray(glossiness, np.float64), MIN_ROUGHNESS) ** 4
    c_diff = diffuse * (1 - _max3(specular))[:, None]
    F = specular + (1 - specular) * ((1 - vh) ** 5)[:, None]
    D = a2 / (np.pi * (nh * nh * (a2 - 1) + 1) ** 2)
    s = nl * np.sqrt(nv * nv * (1 - a2) + a2) + nv * np.sqrt(nl * nl * (1 - a2) + a2)
    vis = np.where(s > 0, 0.5 / np.where(s > 0, s, 1.0), 0.0)
    f = (1 - F) * c_diff / np.pi + F * (D * vis)[:, None]
    return np.where(lit[:, None], f * nl[:, None], 0.0)


# ---------------------------------------------------------------------------------------------
# Integration over directions


def _fibonacci(count: int) -> tuple[int, int]:
    """(F_k, F_(k-1)): the smallest Fibonacci number >= count and its predecessor."""
    a, b = 1, 2
    while b < count:
        a, b = b, a + b
    return b, a


def _unit_square(count: int, npts: int, rng):
    """(npts, M, 2) points of the unit square. rng None: the Fibonacci lattice rule (M = F_k >=
    count, u = ((i + 1/2) / M, frac(i F_(k-1) / M + 1/(2M)))), a deterministic rule that, unlike a
    product grid, has M distinct values along each axis (a lobe's horizon cut aligned with an axis
    costs 1/M, not 1/sqrt(M)). Otherwise one jittered point in each of side^2 >= count strata
    (stratified Monte Carlo, unbiased), fresh for every point."""
    if rng is None:
        m, g = _fibonacci(count)
        i = np.arange(m)
        u = np.stack([(i + 0.5) / m, np.mod(i * g / m + 0.5 / m, 1.0)], axis=-1)
        return np.broadcast_to(u, (npts, m, 2))
    side = max(1, int(np.ceil(np.sqrt(count))))
    i = (np.arange(side * side) // side)[None, :]
    j = (np.arange(side * side) % side)[None, :]
    du, dv = rng.random((npts, side * side)), rng.random((npts, side * side))
    return np.stack([(i + du) / side, (j + dv) / side], axis=-1)


def _to_world(local, t, b, n):
    return local[..., 0:1] * t[:, None] + local[..., 1:2] * b[:, None] + local[..., 2:3] * n[:, None]


def _ggx_half(u, at, ab):
    """Local half vectors distributed as D(h) (n.h) for the anisotropic GGX (stretched slopes)."""
    u1 = np.minimum(u[..., 0], 1 - 1e-12)
    r = np.sqrt(u1 / (1 - u1))
    phi = 2 * np.pi * u[..., 1]
    return _normalize(np.stack([-at[:, None] * r * np.cos(phi), -ab[:, None] * r * np.sin(phi),
                                np.ones_like(r)], axis=-1))


def _ggx_pdf(V, L, n, t, b, at, ab):
    """Solid-angle density of L = reflect(V, h), h ~ D(h) |n.h|: D |n.h| / (4 V.h) (both
    preimages +-h of the half vector counted, D being even)."""
    h = _normalize(V + L)
    vh = _dot(V, h)
    nh = _dot(n, h)
    d = ggx_d(nh, _dot(t, h), _dot(b, h), at[:, None], ab[:, None])
    return np.where(vh > 1e-12, d * np.abs(nh) / (4 * np.maximum(vh, 1e-12)), 0.0)


def _directions(s: Surface, V, samples: int, rng):
    """(L (N, M, 3), mixture density (N, M)): four equal slots per point, sampled as the cosine
    about N, the base GGX lobe (anisotropic), the clearcoat GGX lobe (the base lobe again without
    a coat) and the uniform hemisphere (for the sheen; the cosine again without sheen)."""
    npts = len(s)
    per_slot = max(1, int(np.ceil(samples / 4)))
    n, t, b = _frame(s)
    at, ab = _alphas(s)
    nc = s.clearcoat_normal
    tc, bc = tangent_frame(nc)
    ac = np.maximum(s.clearcoat_roughness, MIN_ROUGHNESS) ** 2
    coat = s.clearcoat > 0
    sheen = _max3(s.sheen_color) > 0
    Vm = V[:, None, :]

    def reflect(h_world):
        return 2 * _dot(Vm, h_world)[..., None] * h_world - Vm

    u = [_unit_square(per_slot, npts, rng) for _ in range(4)]
    # slot 0: cosine about N
    r0 = np.sqrt(u[0][..., 0])
    p0 = 2 * np.pi * u[0][..., 1]
    l0 = _to_world(np.stack([r0 * np.cos(p0), r0 * np.sin(p0), np.sqrt(1 - u[0][..., 0])], -1), t, b, n)
    # slot 1: base GGX
    l1 = reflect(_to_world(_ggx_half(u[1], at, ab), t, b, n))
    # slot 2: clearcoat GGX, or the base GGX
    h2c = _to_world(_ggx_half(u[2], ac, ac), tc, bc, nc)
    h2b = _to_world(_ggx_half(u[2], at, ab), t, b, n)
    l2 = reflect(np.where(coat[:, None, None], h2c, h2b))
    # slot 3: uniform hemisphere, or the cosine
    z = np.where(sheen[:, None], u[3][..., 0], np.sqrt(1 - u[3][..., 0]))
    rr = np.sqrt(np.maximum(1 - z * z, 0.0))
    p3 = 2 * np.pi * u[3][..., 1]
    l3 = _to_world(np.stack([rr * np.cos(p3), rr * np.sin(p3), z], -1), t, b, n)
    L = _normalize(np.concatenate([l0, l1, l2, l3], axis=1))

    nl = _dot(n[:, None], L)
    p_cos = np.maximum(nl, 0) / np.pi
    p_uni = (nl > 0) / (2 * np.pi)
    p_ggx = _ggx_pdf(Vm, L, n[:, None], t[:, None], b[:, None], at, ab)
    p_cc = _ggx_pdf(Vm, L, nc[:, None], tc[:, None], bc[:, None], ac, ac)
    w_cos = (1 + ~sheen) / 4.0
    w_ggx = (1 + ~coat) / 4.0
    pdf = (w_cos[:, None] * p_cos + w_ggx[:, None] * p_ggx + (coat / 4.0)[:, None] * p_cc
           + (sheen / 4.0)[:, None] * p_uni)
    return L, pdf


def _integrate(s: Surface, V, weight_fn, samples, rng, method, iridescence_angle, chunk=64, part=None):
    V = np.asarray(V, np.float64)
    if method == "lattice":
        rng = None
    elif method == "mc":
        rng = np.random.default_rng(0) if rng is None else rng
    else:
        raise ValueError(f"method is 'mc' or 'lattice', not {method!r}")
    npts = len(s)
    mean, err = np.zeros((npts, 3)), np.zeros((npts, 3))
    for start in range(0, npts, chunk):
        idx = np.arange(start, min(start + chunk, npts))
        sub = s.take(idx)
        L, pdf = _directions(sub, V[idx], samples, rng)
        m = L.shape[1]
        rows = np.repeat(np.arange(len(idx)), m)
        parts: dict = {}
        f = brdf_cos(sub.take(rows), V[idx][rows], L.reshape(-1, 3), iridescence_angle=iridescence_angle, parts=parts)
        f = f if part is None else parts[part]
        f = f * weight_fn(L.reshape(-1, 3))
        est = np.where(pdf.reshape(-1, 1) > 0, f / np.maximum(pdf.reshape(-1, 1), 1e-300), 0.0).reshape(len(idx), m, 3)
        mean[idx] = est.mean(axis=1)
        err[idx] = est.std(axis=1) / np.sqrt(m)
    return mean, err


def directional_albedo(s: Surface, V, samples: int = 4096, rng=None, method: str = "mc",
                       iridescence_angle: str = "VdotH", return_error: bool = False, part: str | None = None):
    """(N, 3) the white furnace: the integral of brdf_cos(V, L) over all L (brdf_cos vanishes
    below N's horizon, and the coat below Nc's) under radiance 1. Multi-sample importance
    sampling (balance heuristic) over four equal slots, cosine / base GGX / clearcoat GGX /
    uniform (see _directions), over the unit square: method "mc" jitters strata (rng, default a
    fixed seed), method "lattice" is a deterministic Fibonacci lattice rule through the same maps
    (the same number every run; its error is of the order of the Monte Carlo noise or below). return_error adds the i.i.d. standard error (an upper bound for
    the stratified estimate). Unlit points give 0. part: one of brdf_cos's parts ("base",
    "sheen", "clearcoat") integrated alone instead of the whole."""
    mean, err = _integrate(s, V, lambda L: 1.0, samples, rng, method, iridescence_angle, part=part)
    return (mean, err) if return_error else mean


def environment(s: Surface, V, radiance_fn, samples: int = 4096, rng=None, method: str = "mc",
                iridescence_angle: str = "VdotH", return_error: bool = False):
    """(N, 3) Monte Carlo of the integral of brdf_cos(V, L) * radiance_fn(L) over directions;
    radiance_fn maps (M, 3) unit directions to (M, 3) radiance. Same sampler as
    directional_albedo."""
    mean, err = _integrate(s, V, lambda L: np.asarray(radiance_fn(L), np.float64), samples, rng, method,
                           iridescence_angle)
    return (mean, err) if return_error else mean
