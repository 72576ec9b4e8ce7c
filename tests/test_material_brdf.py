"""The float64 reference for the glTF material extensions (viewer/reference/material_brdf.py)
against the specifications' own properties: neutral values give the core BRDF, reciprocity where
the model is reciprocal, white furnaces, the specular-glossiness workflow, IOR, anisotropy and
iridescence. CPU only, no GL."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from viewer.reference import material_brdf as mb
from viewer.reference import shading

RNG_SEED = 7


def _hemisphere(rng, n, zmin=0.05):
    out = np.empty((0, 3))
    while len(out) < n:
        v = rng.normal(size=(4 * n, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        v[:, 2] = np.abs(v[:, 2])
        out = np.concatenate([out, v[v[:, 2] > zmin]])
    return out[:n]


def _views(cosines):
    c = np.asarray(cosines, np.float64)
    return np.stack([np.sqrt(1 - c * c), np.zeros_like(c), c], axis=1)


@pytest.fixture
def pairs():
    rng = np.random.default_rng(RNG_SEED)
    n = 400
    return rng, n, _hemisphere(rng, n), _hemisphere(rng, n)


# -- neutral values ------------------------------------------------------------------------


def test_neutral_extensions_give_the_core_brdf(pairs):
    """clearcoat 0, sheen colour 0, specular 1 / colour 1 at ior 1.5, iridescence 0, anisotropy 0
    (with their other fields set to anything) give viewer/reference/shading.py's brdf_cos, to
    rounding, at metallic 0 and 1. In between the current Appendix B (mix of a dielectric and a
    metal BRDF, which this reference follows) and shading.py's older lerp form differ, in the
    diffuse only, by exactly (1 - m) m (F_metal - F_dielectric) baseColor / pi * N.L."""
    rng, n, V, L = pairs
    N = np.tile([0.0, 0.0, 1.0], (n, 1))
    base, rough = rng.random((n, 3)), rng.random(n)
    junk = dict(clearcoat_roughness=0.7, clearcoat_normal=_hemisphere(rng, n, 0.5), sheen_roughness=0.4,
                iridescence_ior=1.8, iridescence_thickness=250.0, anisotropy_direction=rng.normal(size=(n, 3)))
    for metal in (np.zeros(n), np.ones(n)):
        s = mb.Surface.make(n, base_color=base, metallic=metal, roughness=rough, normal=N, **junk)
        np.testing.assert_allclose(mb.brdf_cos(s, V, L), shading.brdf_cos(base, metal, rough, N, V, L),
                                   rtol=1e-9, atol=1e-13)
    m = rng.random(n)
    s = mb.Surface.make(n, base_color=base, metallic=m, roughness=rough, normal=N, **junk)
    H = (V + L) / np.linalg.norm(V + L, axis=1, keepdims=True)
    fw = ((1 - np.clip(np.sum(V * H, 1), 0, 1)) ** 5)[:, None]
    f_metal, f_dielectric = base + (1 - base) * fw, 0.04 + 0.96 * fw
    predicted = ((1 - m) * m)[:, None] * (f_metal - f_dielectric) * base / np.pi * L[:, 2:3]
    got = mb.brdf_cos(s, V, L) - shading.brdf_cos(base, m, rough, N, V, L)
    np.testing.assert_allclose(got, predicted, rtol=1e-9, atol=1e-13)
    assert np.abs(predicted).max() > 1e-3  # the two forms really differ in between


def test_unlit_reflects_nothing_and_shows_its_base_colour(pairs):
    rng, n, V, L = pairs
    s = mb.Surface.make(n, base_color=rng.random((n, 3)), metallic=0.0, roughness=0.5, unlit=True)
    assert np.all(mb.brdf_cos(s, V, L) == 0)
    assert np.all(mb.directional_albedo(s, V, samples=64) == 0)
    np.testing.assert_array_equal(mb.unlit_color(s), s.base_color)


# -- reciprocity ---------------------------------------------------------------------------


FEATURES = {
    "core": {},
    "specular": dict(specular_factor=0.6, specular_color=(1.8, 0.7, 0.3)),
    "ior": dict(ior=1.9),
    "ior 0": dict(ior=0.0, specular_color=(0.9, 0.5, 0.2)),
    "iridescence": dict(iridescence=1.0, iridescence_ior=1.4, iridescence_thickness=450.0),
    "anisotropy": dict(anisotropy=0.8),
    "sheen": dict(sheen_color=(0.9, 0.6, 0.3), sheen_roughness=0.5),
    "spec-gloss": dict(specular_glossiness=True, ior=0.0, specular_color=(0.9, 0.5, 0.2)),
}


@pytest.mark.parametrize("feature", list(FEATURES))
def test_reciprocity_where_the_model_is_reciprocal(pairs, feature):
    """f(V, L) = f(L, V): brdf_cos(V, L) / N.L against brdf_cos(L, V) / N.V, for the core and each
    single feature whose spec model is reciprocal (iridescence with cos(theta_1) = V.H; the sheen
    with its full albedo scaling min(1 - E(N.V), 1 - E(N.L)))."""
    rng, n, V, L = pairs
    s = mb.Surface.make(n, base_color=rng.random((n, 3)), metallic=rng.random(n), roughness=rng.random(n),
                        anisotropy_direction=rng.normal(size=(n, 3)), **FEATURES[feature])
    forward = mb.brdf_cos(s, V, L) / L[:, 2:3]
    backward = mb.brdf_cos(s, L, V) / V[:, 2:3]
    np.testing.assert_allclose(forward, backward, rtol=1e-9, atol=1e-12)


def test_clearcoat_and_per_pixel_iridescence_are_not_reciprocal(pairs):
    """The clearcoat spec weighs the layers by clearcoat * Fc(|V.Nc|), a function of V alone
    ("Discussion"), so f(V, L) != f(L, V); with the material m and the coat lobe c (both
    reciprocal) f(V, L) = (1 - w(V)) m + w(V) c exactly, which predicts f(L, V) from f(V, L).
    The iridescence Fresnel taken at N.V (iridescence_angle="NdotV") is not reciprocal either."""
    rng, n, V, L = pairs
    common = dict(base_color=rng.random((n, 3)), metallic=rng.random(n), roughness=rng.random(n))
    s = mb.Surface.make(n, clearcoat=0.8, clearcoat_roughness=0.3, **common)
    bare = mb.Surface.make(n, **common)
    f_vl, f_lv = mb.brdf_cos(s, V, L) / L[:, 2:3], mb.brdf_cos(s, L, V) / V[:, 2:3]
    m = mb.brdf_cos(bare, V, L) / L[:, 2:3]
    w_v, w_l = mb.clearcoat_weight(s, V)[:, None], mb.clearcoat_weight(s, L)[:, None]
    c = (f_vl - (1 - w_v) * m) / w_v
    np.testing.assert_allclose(f_lv, (1 - w_l) * m + w_l * c, rtol=1e-8, atol=1e-12)
    assert np.max(np.abs(f_vl - f_lv) / np.maximum(f_vl, 1e-12)) > 0.05
    irid = mb.Surface.make(n, iridescence=1.0, iridescence_thickness=450.0, **common)
    g_vl = mb.brdf_cos(irid, V, L, iridescence_angle="NdotV") / L[:, 2:3]
    g_lv = mb.brdf_cos(irid, L, V, iridescence_angle="NdotV") / V[:, 2:3]
    assert np.max(np.abs(g_vl - g_lv) / np.maximum(g_vl, 1e-12)) > 0.05


def test_clearcoat_is_the_specs_layering_formula(pairs):
    """KHR_materials_clearcoat, "Implementation": coated = mix(material, clearcoat_brdf,
    clearcoat * (0.04 + 0.96 (1 - |V.Nc|)^5)), clearcoat_brdf = D V of GGX at
    clearcoatRoughness^2, here with Nc = N: the lobe is shading.py's white metal (F = 1)."""
    rng, n, V, L = pairs
    N = np.tile([0.0, 0.0, 1.0], (n, 1))
    base, m, rough, cc, ccr = rng.random((n, 3)), rng.random(n), rng.random(n), rng.random(n), rng.random(n)
    s = mb.Surface.make(n, base_color=base, metallic=m, roughness=rough, clearcoat=cc, clearcoat_roughness=ccr)
    bare = mb.Surface.make(n, base_color=base, metallic=m, roughness=rough)
    w = (cc * (0.04 + 0.96 * (1 - V[:, 2]) ** 5))[:, None]
    lobe = shading.brdf_cos(np.ones((n, 3)), np.ones(n), ccr, N, V, L)
    np.testing.assert_allclose(mb.brdf_cos(s, V, L), (1 - w) * mb.brdf_cos(bare, V, L) + w * lobe,
                               rtol=1e-9, atol=1e-13)


# -- white furnaces ------------------------------------------------------------------------

COSINES = (1.0, 0.7, 0.4, 0.2, 0.1)
ROUGHNESS = (0.3, 0.6, 1.0)


def _sweep():
    nv, r = np.meshgrid(COSINES, ROUGHNESS, indexing="ij")
    return _views(nv.ravel()), nv.size, r.ravel()


def _furnace(make):
    V, n, r = _sweep()
    s = make(n, r)
    mc, err = mb.directional_albedo(s, V, samples=4096, rng=np.random.default_rng(RNG_SEED), return_error=True)
    grid = mb.directional_albedo(s, V, samples=4096, method="lattice")
    return mc.reshape(len(COSINES), len(ROUGHNESS), 3), grid.reshape(len(COSINES), len(ROUGHNESS), 3), err


def _check_furnace(mc, grid, expected):
    """<= 1 + 0.5 % everywhere (the seed-to-seed spread at 4096 samples is <= 0.2 %), the
    stratified Monte Carlo and the deterministic lattice rule within 1 %, and the table."""
    assert mc.max() <= 1.005, mc[..., 0]
    assert grid.max() <= 1.005, grid[..., 0]
    np.testing.assert_allclose(mc, grid, rtol=0.01)
    np.testing.assert_allclose(mc[..., 0], np.array(expected), atol=0.01)


def test_white_lambert_furnace_is_one():
    """The estimator itself: a white Lambertian base (specular 0) gives 1 within 0.5 %."""
    mc, grid, _ = _furnace(lambda n, r: mb.Surface.make(n, base_color=1.0, metallic=0.0, roughness=r,
                                                         specular_factor=0.0))
    np.testing.assert_allclose(mc, 1.0, atol=0.005)
    np.testing.assert_allclose(grid, 1.0, atol=0.005)


def test_furnace_clearcoat_over_rough_white_metal():
    """Clearcoat 1 at clearcoat roughness 0.2 over a white metal; rows N.V = 1, 0.7, 0.4, 0.2,
    0.1, columns roughness 0.3, 0.6, 1.0 (the bare metal in brackets: single-scattering GGX loses
    energy, the coat's Fresnel share, lost to the metal, comes back almost whole from the coat):

        N.V   r=0.3           r=0.6           r=1.0
        1.0   0.991 (0.991)   0.831 (0.825)   0.334 (0.307)
        0.7   0.985 (0.985)   0.802 (0.795)   0.405 (0.379)
        0.4   0.969 (0.966)   0.810 (0.785)   0.556 (0.499)
        0.2   0.934 (0.913)   0.879 (0.826)   0.761 (0.643)
        0.1   0.915 (0.886)   0.914 (0.885)   0.863 (0.760)
    """
    mc, grid, _ = _furnace(lambda n, r: mb.Surface.make(n, base_color=1.0, metallic=1.0, roughness=r,
                                                         clearcoat=1.0, clearcoat_roughness=0.2))
    _check_furnace(mc, grid, [[0.991, 0.831, 0.334], [0.985, 0.802, 0.405], [0.969, 0.810, 0.556],
                              [0.934, 0.879, 0.761], [0.915, 0.914, 0.863]])
    bare, _, _ = _furnace(lambda n, r: mb.Surface.make(n, base_color=1.0, metallic=1.0, roughness=r))
    assert np.all(mc >= bare - 0.003)  # the coat adds more than it hides over a lossy metal


def test_furnace_sheen_over_white_diffuse():
    """sheenColor 1 over a white Lambertian base (specular 0, roughness 0.5); columns are the
    sheen roughness 0.3, 0.6, 1.0. Below 1 at normal view because min(1 - E(N.V), 1 - E(N.L))
    also darkens the base for light from grazing N.L:

        N.V   s=0.3   s=0.6   s=1.0
        1.0   0.929   0.872   0.864
        0.7   0.948   0.939   0.936
        0.4   0.977   0.982   0.981
        0.2   0.994   0.997   0.997
        0.1   0.997   0.999   0.998
    """
    mc, grid, _ = _furnace(lambda n, r: mb.Surface.make(n, base_color=1.0, metallic=0.0, roughness=0.5,
                                                         specular_factor=0.0, sheen_color=1.0, sheen_roughness=r))
    _check_furnace(mc, grid, [[0.929, 0.872, 0.864], [0.948, 0.939, 0.936], [0.977, 0.982, 0.981],
                              [0.994, 0.997, 0.997], [0.997, 0.999, 0.998]])


def test_furnace_clearcoat_over_sheen_over_white_diffuse():
    """Clearcoat 1 (roughness 0.2) over sheenColor 1 over the white Lambertian base; columns the
    sheen roughness 0.3, 0.6, 1.0. At grazing view the coat's own GGX lobe (alpha 0.04) loses
    more to shadowing than the base it covers would:

        N.V   s=0.3   s=0.6   s=1.0
        1.0   0.931   0.876   0.870
        0.7   0.951   0.941   0.939
        0.4   0.980   0.982   0.983
        0.2   0.987   0.989   0.990
        0.1   0.957   0.958   0.956
    """
    mc, grid, _ = _furnace(lambda n, r: mb.Surface.make(n, base_color=1.0, metallic=0.0, roughness=0.5,
                                                         specular_factor=0.0, sheen_color=1.0, sheen_roughness=r,
                                                         clearcoat=1.0, clearcoat_roughness=0.2))
    _check_furnace(mc, grid, [[0.931, 0.876, 0.870], [0.951, 0.941, 0.939], [0.980, 0.982, 0.983],
                              [0.987, 0.989, 0.990], [0.957, 0.958, 0.956]])


def test_the_core_white_dielectric_gains_energy_at_grazing_view():
    """Not a bug of this reference: Appendix B's fresnel_mix weighs the diffuse by 1 - F(V.H)
    and says it "breaks ... energy conservation". A white dielectric (roughness 0.3) reflects
    1.06 at N.V 0.4 and 1.28 at N.V 0.1 (shading.py's BRDF integrates to the same); so a sheen
    furnace over a white *dielectric* exceeds 1 too, and the sheen furnace above uses specular 0."""
    V = _views([1.0, 0.4, 0.1])
    s = mb.Surface.make(3, base_color=1.0, metallic=0.0, roughness=0.3)
    a = mb.directional_albedo(s, V, samples=4096, method="lattice")[:, 0]
    np.testing.assert_allclose(a, [1.000, 1.060, 1.284], atol=0.006)


def test_environment_integrates_radiance_times_brdf():
    """environment() with radiance 1 is the furnace (same samples); a white Lambertian base under
    radiance max(L.z, 0) reflects (1/pi) * integral cos^2 = 2/3."""
    V = _views([1.0, 0.5, 0.15])
    s = mb.Surface.make(3, base_color=1.0, metallic=0.0, roughness=0.5, specular_factor=0.0)
    one = mb.environment(s, V, lambda L: np.ones_like(L), samples=4096, method="lattice")
    np.testing.assert_array_equal(one, mb.directional_albedo(s, V, samples=4096, method="lattice"))
    sky = mb.environment(s, V, lambda L: np.repeat(np.maximum(L[:, 2:3], 0), 3, 1), samples=4096)
    np.testing.assert_allclose(sky, 2 / 3, rtol=0.005)


# -- sheen ---------------------------------------------------------------------------------


def test_sheen_albedo_against_monte_carlo_table_and_lookup():
    """sheen_albedo (a product Gauss rule) against plain Monte Carlo of charlie_d *
    sheen_visibility * N.L (uniform directions, 300k) within 1 %; the table is float32
    (32, 32), [row j, column i] = E(cos (i+.5)/32, roughness (j+.5)/32); brdf_cos's interpolated
    lookup (log E, cubic Hermite in N.V) is within 1e-4 of the direct rule."""
    rng = np.random.default_rng(RNG_SEED)
    m = 300_000
    z, phi = rng.random(m), 2 * np.pi * rng.random(m)
    L = np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], 1)
    for r, mu in ((0.3, 0.2), (0.3, 0.7), (0.8, 0.2), (0.8, 0.9), (1.0, 0.5)):
        v = np.array([np.sqrt(1 - mu * mu), 0.0, mu])
        h = (L + v) / np.linalg.norm(L + v, axis=1, keepdims=True)
        f = mb.charlie_d(h[:, 2], r) * mb.sheen_visibility(mu, z, r) * z * 2 * np.pi
        assert abs(f.mean() - mb.sheen_albedo(mu, r)) <= max(0.01 * f.mean(), 4 * f.std() / np.sqrt(m)), (r, mu)
    table = mb.sheen_albedo_table(32)
    assert table.shape == (32, 32) and table.dtype == np.float32
    c = (np.arange(32) + 0.5) / 32
    for j, i in ((3, 20), (20, 3), (31, 0), (16, 16)):
        assert table[j, i] == pytest.approx(mb.sheen_albedo(c[i], c[j]), rel=1e-6)
    mu = np.concatenate([np.logspace(-4, -1, 60), np.linspace(0.1, 1, 241)])
    for r in (0.05, 0.3, 0.9):
        np.testing.assert_allclose(mb._sheen_albedo_lookup(mu, np.full(301, r)), mb.sheen_albedo(mu, r), atol=1e-4)


def test_the_renderers_sheen_table_is_the_references():
    """viewer/render/lighting/sheen_table.py, what the shaders look up, against the reference:
    E at its columns (cos theta = i / 31) and rows (roughness (j + 0.5) / 32) within 1.2e-3, the
    visibility's q = 1 / (1 + Lambda) with the reference's own Lambda, and the Lambertian term as
    the cosine-weighted mean of max(E(v), E(l)) by the reference's own E."""
    from viewer.render.lighting import sheen_table

    table = sheen_table.sheen_albedo_table()
    size = table.shape[1]
    cos_v, rough = sheen_table.columns(size), (np.arange(size) + 0.5) / size
    assert cos_v[0] == 0.0 and cos_v[-1] == 1.0
    for j in (0, 3, 16, 31):
        e = mb.sheen_albedo(np.maximum(cos_v, 1e-4), rough[j])
        np.testing.assert_allclose(table[j, :, 0], e, atol=1.2e-3, rtol=4e-3)  # 0.3 % at the grazing corner, E = 11.7
        q = 1.0 / (1.0 + mb.sheen_lambda(np.maximum(cos_v, 1e-4), rough[j]))
        np.testing.assert_allclose(table[j, 1:, 2], q[1:], rtol=1e-5)  # at cos 0 both are ~e^-17
        assert table[j, 0, 2] < 1e-6
        x, w = np.polynomial.legendre.leggauss(64)
        mu = 0.5 * (x + 1.0)
        e_l = mb.sheen_albedo(mu, rough[j])
        for i in (0, 10, 31):
            want = np.sum(0.5 * w * 2.0 * mu * np.maximum(e[i], e_l))
            assert table[j, i, 1] == pytest.approx(want, abs=2e-3, rel=4e-3), (j, i)


def test_the_specs_sheen_gains_energy_at_grazing_low_roughness():
    """The spec's Charlie sheen (its fitted Lambda, sheenRoughness^2 as alpha_g) is not energy
    conserving at grazing view for sheenRoughness below about 0.27: E(N.V 0.02) is 1.63 at
    roughness 0.1 and the table holds values up to 3.24 (at roughness 1/64, N.V 1/64). The fit
    undershoots the Smith Lambda of the Charlie distribution there (from the projected-area
    identity: 3.6 against 1.2 at alpha 0.01, N.V 0.7; within ~15 % for alpha >= 0.1). brdf_cos
    clamps the albedo scaling at 0; the sheen itself stays as the spec defines it."""
    assert mb.sheen_albedo(0.02, 0.1) == pytest.approx(1.63, abs=0.01)
    assert mb.sheen_albedo(0.5, 0.1) < 0.01
    assert mb.sheen_albedo_table(32).max() == pytest.approx(3.24, abs=0.01)
    mu = np.concatenate([np.logspace(-4, -1, 31), np.linspace(0.1, 1, 91)])
    assert mb.sheen_albedo(mu, 0.3).max() < 1.0 and mb.sheen_albedo(mu, 0.2).max() > 1.0


# -- specular-glossiness -------------------------------------------------------------------


def test_specular_glossiness_dielectric_in_disguise(pairs):
    """specular 0.04, diffuse = base colour, glossiness = 1 - roughness against the metallic-
    roughness dielectric: the same specular lobe and Fresnel, but the spec-gloss c_diff is
    diffuse * (1 - max(specular)) = 0.96 baseColor, so it is darker by exactly
    0.04 (1 - F) baseColor / pi * N.L. (The 0.96 was in the original glTF 2.0 core too, c_diff =
    lerp(baseColor * (1 - 0.04), black, metallic); the current Appendix B dropped it.)"""
    rng, n, V, L = pairs
    base, rough = rng.random((n, 3)), rng.random(n)
    N = np.tile([0.0, 0.0, 1.0], (n, 1))
    sg = mb.from_specular_glossiness(base, np.full((n, 3), 0.04), 1 - rough, N)
    mr = mb.Surface.make(n, base_color=base, metallic=0.0, roughness=rough, normal=N)
    H = (V + L) / np.linalg.norm(V + L, axis=1, keepdims=True)
    F = 0.04 + 0.96 * (1 - np.clip(np.sum(V * H, 1), 0, 1)) ** 5
    expected = 0.04 * (1 - F)[:, None] * base / np.pi * L[:, 2:3]
    np.testing.assert_allclose(mb.brdf_cos(mr, V, L) - mb.brdf_cos(sg, V, L), expected, rtol=1e-9, atol=1e-14)


def test_specular_glossiness_path_is_the_specs_brdf(pairs):
    """from_specular_glossiness through brdf_cos equals the BRDF written from the archived spec's
    equations, for coloured specular too; the plain KHR_materials_specular conversion (ior 0,
    specularColor = specular, without the per-channel diffuse weight) equals it for a grey
    specular and is off by (F - max(F)) c_diff / pi * N.L for a coloured one."""
    rng, n, V, L = pairs
    N = np.tile([0.0, 0.0, 1.0], (n, 1))
    diffuse, gloss = rng.random((n, 3)), rng.random(n)
    for specular in (rng.random((n, 3)), np.repeat(rng.random((n, 1)), 3, axis=1)):
        sg = mb.from_specular_glossiness(diffuse, specular, gloss, N)
        direct = mb.brdf_cos_specular_glossiness(diffuse, specular, gloss, N, V, L)
        np.testing.assert_allclose(mb.brdf_cos(sg, V, L), direct, rtol=1e-9, atol=1e-13)
        converted = mb.brdf_cos(replace(sg, specular_glossiness=np.zeros(n, bool)), V, L)
        H = (V + L) / np.linalg.norm(V + L, axis=1, keepdims=True)
        F = specular + (1 - specular) * ((1 - np.clip(np.sum(V * H, 1), 0, 1)) ** 5)[:, None]
        c_diff = diffuse * (1 - specular.max(axis=1))[:, None]
        predicted = (F - F.max(axis=1, keepdims=True)) * c_diff / np.pi * L[:, 2:3]
        np.testing.assert_allclose(converted - direct, predicted, rtol=1e-9, atol=1e-13)


# -- ior -----------------------------------------------------------------------------------


def test_ior_sets_f0_and_ior_zero_is_a_mirror_fresnel(pairs):
    """dielectric_f0 = ((ior - 1)/(ior + 1))^2 (0.04 at 1.5, 0 at 1, 0.172 at 2.42), and 1 at
    ior 0. At V = L = N (V.H = 1) a black dielectric reflects F0 * D * Vis, so the BRDF scales as
    F0(ior) / 0.04. At ior 0 the Fresnel is 1 in every direction: a dielectric of any base colour
    reflects exactly as a white metal (the diffuse weight 1 - max(F) is 0)."""
    iors = np.array([1.0, 1.33, 1.5, 1.76, 2.42, 0.0])
    np.testing.assert_allclose(mb.dielectric_f0(iors), [0.0, (0.33 / 2.33) ** 2, 0.04, (0.76 / 2.76) ** 2,
                                                        (1.42 / 3.42) ** 2, 1.0], rtol=1e-12)
    k = len(iors)
    N = np.tile([0.0, 0.0, 1.0], (k, 1))
    s = mb.Surface.make(k, base_color=0.0, metallic=0.0, roughness=0.4, ior=iors)
    f = mb.brdf_cos(s, N, N)[:, 0]
    np.testing.assert_allclose(f / f[2], mb.dielectric_f0(iors) / 0.04, rtol=1e-12)
    rng, n, V, L = pairs
    rough = rng.random(n)
    zero = mb.Surface.make(n, base_color=rng.random((n, 3)), metallic=0.0, roughness=rough, ior=0.0)
    mirror = mb.Surface.make(n, base_color=1.0, metallic=1.0, roughness=rough)
    np.testing.assert_allclose(mb.brdf_cos(zero, V, L), mb.brdf_cos(mirror, V, L), rtol=1e-12, atol=1e-15)


# -- anisotropy ----------------------------------------------------------------------------


def test_anisotropy_zero_is_isotropic_and_d_is_normalised(pairs):
    """Strength 0 with any direction is the isotropic core (shading.py); the anisotropic D
    satisfies the microfacet normalisation integral D (n.h) dw = 1 for alpha_t != alpha_b."""
    rng, n, V, L = pairs
    N = np.tile([0.0, 0.0, 1.0], (n, 1))
    base, rough = rng.random((n, 3)), rng.random(n)
    s = mb.Surface.make(n, base_color=base, metallic=1.0, roughness=rough, anisotropy=0.0,
                        anisotropy_direction=rng.normal(size=(n, 3)))
    np.testing.assert_allclose(mb.brdf_cos(s, V, L), shading.brdf_cos(base, np.ones(n), rough, N, V, L),
                               rtol=1e-9, atol=1e-13)
    one_minus_c, wc = mb._panel_rule(np.concatenate([[0.0], np.logspace(-6, 0, 13)]), 16)
    p, wp = mb._panel_rule(np.linspace(0, 2 * np.pi, 17), 24)
    C, P = np.meshgrid(1 - one_minus_c, p, indexing="ij")
    S = np.sqrt(1 - C * C)
    for at, ab in ((0.3, 0.05), (1.0, 0.2), (0.5, 0.5)):
        d = mb.ggx_d(C, S * np.cos(P), S * np.sin(P), at, ab)
        assert np.sum(d * C * wc[:, None] * wp[None, :]) == pytest.approx(1.0, abs=1e-9), (at, ab)


def test_anisotropy_stretches_the_lobe_along_its_direction():
    """Strength 1 along T: alpha_t = 1, alpha_b = alpha. Seen head-on (V = N), the lobe across T
    (L tilted towards B) keeps the isotropic shape exactly, scaled by alpha_b / alpha_t (also at
    strength 0.5, alpha_t = mix(alpha, 1, 0.25)); along T it is far wider: at 30 degrees it keeps
    > 50 % of its peak, across T < 10 %."""
    deg = np.radians([0.0, 10.0, 20.0, 30.0, 45.0, 60.0])
    k = len(deg)
    N = np.tile([0.0, 0.0, 1.0], (k, 1))
    along = np.stack([np.sin(deg), np.zeros(k), np.cos(deg)], 1)
    across = np.stack([np.zeros(k), np.sin(deg), np.cos(deg)], 1)
    common = dict(base_color=1.0, metallic=1.0, roughness=0.3, anisotropy_direction=(1.0, 0.0, 0.0))
    aniso = mb.Surface.make(k, anisotropy=1.0, **common)
    iso = mb.Surface.make(k, anisotropy=0.0, **common)
    f_along = mb.brdf_cos(aniso, N, along)[:, 0]
    f_across = mb.brdf_cos(aniso, N, across)[:, 0]
    f_iso = mb.brdf_cos(iso, N, across)[:, 0]
    np.testing.assert_allclose(f_across / f_iso, 0.09, rtol=1e-9)  # alpha_b / alpha_t = 0.09 / 1
    half = mb.Surface.make(k, anisotropy=0.5, **common)  # alpha_t = mix(0.09, 1, 0.5^2) = 0.3175
    np.testing.assert_allclose(mb.brdf_cos(half, N, across)[:, 0] / f_iso, 0.09 / 0.3175, rtol=1e-9)
    assert np.all(f_along[1:] / f_along[0] > f_across[1:] / f_across[0])
    assert f_along[3] / f_along[0] > 0.5 > 0.1 > f_across[3] / f_across[0]


# -- iridescence ---------------------------------------------------------------------------


def test_iridescence_factor_zero_is_no_iridescence(pairs):
    rng, n, V, L = pairs
    common = dict(base_color=rng.random((n, 3)), metallic=rng.random(n), roughness=rng.random(n))
    plain = mb.Surface.make(n, **common)
    off = mb.Surface.make(n, iridescence=0.0, iridescence_ior=1.8, iridescence_thickness=rng.random(n) * 1000, **common)
    np.testing.assert_array_equal(mb.brdf_cos(off, V, L), mb.brdf_cos(plain, V, L))
    on = mb.Surface.make(n, iridescence=1.0, iridescence_thickness=400.0, **common)
    assert np.max(np.abs(mb.brdf_cos(on, V, L) - mb.brdf_cos(plain, V, L))) > 1e-3


def test_iridescence_replaces_the_fresnel_of_both_layers(pairs):
    """KHR_materials_iridescence: the metal's Fresnel becomes mix(Schlick(baseColor),
    iridescent_fresnel(baseColor), iridescence), the (black) dielectric's mix(Schlick(0.04),
    iridescent_fresnel(0.04), iridescence), both at V.H: the BRDF divided by a white metal's
    (F = 1, same lobe) is that Fresnel."""
    rng, n, V, L = pairs
    base, rough, d = rng.random((n, 3)), rng.random(n), 100 + 700 * rng.random(n)
    H = (V + L) / np.linalg.norm(V + L, axis=1, keepdims=True)
    vh = np.clip(np.sum(V * H, 1), 0, 1)
    lobe = mb.brdf_cos(mb.Surface.make(n, base_color=1.0, metallic=1.0, roughness=rough), V, L)
    irid = dict(iridescence=0.6, iridescence_ior=1.45, iridescence_thickness=d, roughness=rough)
    one = np.ones(3)
    for metallic, f0 in ((1.0, base), (0.0, np.full((n, 3), 0.04))):
        s = mb.Surface.make(n, base_color=base if metallic else 0.0, metallic=metallic, **irid)
        film = mb.iridescence_fresnel(1.0, 1.45, d, f0, vh)
        expected = 0.4 * mb.schlick(f0, one, vh) + 0.6 * film
        np.testing.assert_allclose(mb.brdf_cos(s, V, L) / lobe, expected, rtol=1e-9)


def test_iridescence_at_zero_thickness_is_close_to_no_film_but_not_equal():
    """A film of thickness 0 should vanish. The spec's approximation does not quite: at normal
    incidence over F0 0.04 it gives (0.0438, 0.0392, 0.0385), red 9.6 % high, because its
    spectral term at zero path difference is the Rec.709 colour of equal-energy white,
    XYZ_TO_REC709 @ (1, 1, 1) = (1.205, 0.948, 0.909), not (1, 1, 1) (with a flat, white
    sensitivity the same sum gives 0.0401); off normal its two Schlick interfaces (air-film,
    film-base) are not one Schlick of the base: 0.262 against 0.201 at cos 0.3. Over a metal
    (F0 0.9, 0.6, 0.3) at normal incidence it is within 3 % (0.905, 0.595, 0.292)."""
    s0 = mb.eval_sensitivity(np.zeros(1), np.zeros((1, 3)))[0]
    np.testing.assert_allclose(s0, mb.XYZ_TO_REC709 @ np.ones(3), atol=2e-3)
    cos = np.array([1.0, 0.7, 0.3])
    one = np.ones(3)
    f = mb.iridescence_fresnel(1.0, 1.3, 0.0, np.full((3, 3), 0.04), cos)
    np.testing.assert_allclose(f[0], [0.0438, 0.0392, 0.0385], atol=2e-4)
    assert f[2, 1] == pytest.approx(0.246, abs=2e-3)
    no_film = mb.schlick(0.04 * one, one, cos)
    assert abs(f[0, 1] / no_film[0, 1] - 1) < 0.03 and f[0, 0] / no_film[0, 0] - 1 > 0.09
    flat = mb.iridescence_fresnel(1.0, 1.3, 0.0, np.full((3, 3), 0.04), cos,
                                  sensitivity=lambda opd, shift: np.cos(shift))
    np.testing.assert_allclose(flat[0], 0.04, rtol=0.003)
    assert flat[2, 0] == pytest.approx(0.249, abs=2e-3) and no_film[2, 0] == pytest.approx(0.201, abs=1e-3)
    metal_f0 = np.array([[0.9, 0.6, 0.3]])
    metal = mb.iridescence_fresnel(1.0, 1.3, 0.0, metal_f0, np.array([1.0]))
    np.testing.assert_allclose(metal, [[0.905, 0.595, 0.292]], atol=1e-3)


def test_iridescence_thick_film_colours_and_total_internal_reflection():
    """The film colours the reflection (a 300 nm film on F0 0.04 is far from grey), and a film
    of lower IOR than the outside reflects everything beyond its critical angle (the spec's
    total internal reflection branch returns 1)."""
    f = mb.iridescence_fresnel(1.0, 1.3, 300.0, np.full((1, 3), 0.04), np.array([0.9]))[0]
    assert f.max() - f.min() > 0.01
    tir = mb.iridescence_fresnel(1.5, 1.2, 300.0, np.full((2, 3), 0.04), np.array([0.2, 0.99]))
    np.testing.assert_array_equal(tir[0], 1.0)
    assert np.all(tir[1] < 1.0)
