// KHR_materials_anisotropy: the base's GGX stretched along a direction in the tangent plane
// (s.anisotropy_direction, already rotated, world space): alpha_t = mix(alpha, 1, strength^2)
// along it, alpha_b = alpha across, with the matching height-correlated Smith visibility.
// Compiled in where the scene has anisotropy (MAT_ANISOTROPY).

#ifdef MAT_ANISOTROPY
float d_ggx_aniso(float n_dot_h, float t_dot_h, float b_dot_h, float at, float ab) {
    float a2 = at * ab;
    vec3 f = vec3(ab * t_dot_h, at * b_dot_h, a2 * n_dot_h);
    float w2 = a2 / max(dot(f, f), 1e-30);
    return a2 * w2 * w2 / PI;
}

float v_ggx_aniso(float n_dot_v, float n_dot_l, float t_dot_v, float b_dot_v, float t_dot_l, float b_dot_l,
                  float at, float ab) {
    float gv = n_dot_l * length(vec3(at * t_dot_v, ab * b_dot_v, n_dot_v));
    float gl = n_dot_v * length(vec3(at * t_dot_l, ab * b_dot_l, n_dot_l));
    return 0.5 / max(gv + gl, 1e-30);
}

// D * V of the anisotropic lobe for alpha `a` (isotropic roughness squared).
float aniso_dv(Surface s, vec3 N, vec3 V, vec3 L, vec3 H, float a, float n_dot_v, float n_dot_l, float n_dot_h) {
    vec3 T = s.anisotropy_direction;
    vec3 B = cross(N, T);
    float at = mix(a, 1.0, s.anisotropy * s.anisotropy);
    return d_ggx_aniso(n_dot_h, dot(T, H), dot(B, H), at, a)
        * v_ggx_aniso(n_dot_v, n_dot_l, dot(T, V), dot(B, V), dot(T, L), dot(B, L), at, a);
}

// The isotropic roughness whose lobe loses as much energy as the stretched one: alpha =
// sqrt((alpha_t^2 + alpha_b^2) / 2). Image-based light reads its split-sum table and its
// prefiltered level there (against the float64 reference's directional albedo: within 0.05 from
// strength 0 to 1, where alpha_t alone is 0.2 too dark and sqrt(alpha_t alpha_b) 0.4 too bright).
float aniso_environment_roughness(Surface s, float rough) {
    float a = rough * rough;
    float at = mix(a, 1.0, s.anisotropy * s.anisotropy);
    return sqrt(sqrt(0.5 * (at * at + a * a)));
}

#endif
