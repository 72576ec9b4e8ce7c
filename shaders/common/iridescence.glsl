// KHR_materials_iridescence: a thin dielectric film over the base (Belcour and Barla 2017, as the
// extension describes it): the base's Fresnel becomes the film's interference, evaluated at the
// view angle (once per pixel, not per light: a cost llvmpipe could not pay per light) with the
// two-bounce series and the extension's Gaussian fit of the CIE sensitivity, then to linear
// Rec.709. mix(F, F_film, factor) replaces F. Compiled in where the scene has it (MAT_IRIDESCENCE).

#ifdef MAT_IRIDESCENCE
float sq(float x) { return x * x; }
vec3 sq(vec3 x) { return x * x; }

float ior_to_f0(float n, float outside) { return sq((n - outside) / (n + outside)); }
vec3 ior_to_f0(vec3 n, float outside) { return sq((n - outside) / (n + outside)); }
vec3 f0_to_ior(vec3 f0) {
    vec3 r = sqrt(clamp(f0, 0.0, 0.9999));
    return (1.0 + r) / (1.0 - r);
}

// The phase-shifted sensitivity of the eye to a film of optical path difference `opd` (nm),
// Fourier-domain Gaussian fit of the XYZ matching functions, to linear Rec.709.
vec3 film_sensitivity(float opd, vec3 shift) {
    float phase = 2.0 * PI * opd * 1.0e-9;
    const vec3 value = vec3(5.4856e-13, 4.4201e-13, 5.2481e-13);
    const vec3 position = vec3(1.6810e+06, 1.7953e+06, 2.2084e+06);
    const vec3 variance = vec3(4.3278e+09, 9.3046e+09, 6.6121e+09);
    vec3 xyz = value * sqrt(2.0 * PI * variance) * cos(position * phase + shift) * exp(-phase * phase * variance);
    xyz.x += 9.7470e-14 * sqrt(2.0 * PI * 4.5282e+09) * cos(2.2399e+06 * phase + shift.x) * exp(-4.5282e+09 * phase * phase);
    xyz /= 1.0685e-7;
    const mat3 xyz_to_rec709 = mat3(3.2404542, -0.9692660, 0.0556434, -1.5371385, 1.8760108, -0.2040259,
                                    -0.4985314, 0.0415560, 1.0572252);
    return xyz_to_rec709 * xyz;
}

// Reflectance of the film (index `film_ior`, `thickness` nm) over a base of reflectance f0, from
// outside (air) at cos_theta.
vec3 film_fresnel(float film_ior, float thickness, vec3 base_f0, float cos_theta) {
    float n2 = mix(1.0, film_ior, smoothstep(0.0, 0.03, thickness));  // no film, no interference
    float sin2_sq = sq(1.0 / n2) * (1.0 - sq(cos_theta));
    float cos2_sq = 1.0 - sin2_sq;
    if (cos2_sq < 0.0) return vec3(1.0);  // total internal reflection
    float cos2 = sqrt(cos2_sq);
    float r12 = ior_to_f0(n2, 1.0);
    float R12 = r12 + (1.0 - r12) * pow5(1.0 - cos_theta);
    float T121 = 1.0 - R12;
    float phi12 = n2 < 1.0 ? PI : 0.0;
    float phi21 = PI - phi12;
    vec3 base_ior = f0_to_ior(base_f0);
    vec3 r1 = ior_to_f0(base_ior, n2);
    vec3 R23 = r1 + (1.0 - r1) * pow5(1.0 - cos2);
    vec3 phi23 = vec3(base_ior.r < n2 ? PI : 0.0, base_ior.g < n2 ? PI : 0.0, base_ior.b < n2 ? PI : 0.0);
    float opd = 2.0 * n2 * thickness * cos2;
    vec3 phi = vec3(phi21) + phi23;
    vec3 R123 = clamp(R12 * R23, 1e-5, 0.9999);
    vec3 r123 = sqrt(R123);
    vec3 Rs = sq(T121) * R23 / (1.0 - R123);
    vec3 I = R12 + Rs;
    vec3 Cm = Rs - T121;
    for (int m = 1; m <= 2; ++m) {
        Cm *= r123;
        I += Cm * 2.0 * film_sensitivity(float(m) * opd, float(m) * phi);
    }
    return max(I, vec3(0.0));
}
#endif
