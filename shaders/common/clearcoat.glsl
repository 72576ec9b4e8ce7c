// KHR_materials_clearcoat: a dielectric (ior 1.5, F0 0.04) GGX lobe on top of the material, with
// its own roughness and normal, mixed in as the extension writes it: mix(material, coat lobe,
// factor * F_c(n_c . v)). So what lies below (the base, its sheen, the emission) is dimmed by
// 1 - factor * F_c(n_c . v), and the coat lobe is weighted by the same Fresnel at the view.
// Compiled in where the scene has a clearcoat (MAT_CLEARCOAT); needs common/brdf.glsl's lobes.

#ifdef MAT_CLEARCOAT
const float COAT_F0 = 0.04;

// How much of what is below the coat reaches the eye.
float coat_attenuation(Surface s, vec3 V) {
    float n_dot_v = clamp(dot(s.clearcoat_normal, V), 1e-4, 1.0);
    return 1.0 - s.clearcoat * (COAT_F0 + (1.0 - COAT_F0) * pow5(1.0 - n_dot_v));
}

// The coat's own reflection of light from L (H: the half vector), times its cosine, factor and
// Fresnel at the view (1 - s.coat_below, made once per pixel by surface_view).
vec3 coat_brdf_cos(Surface s, vec3 V, vec3 L, vec3 H) {
    vec3 Nc = s.clearcoat_normal;
    float n_dot_l = dot(Nc, L);
    float n_dot_v = clamp(dot(Nc, V), 1e-4, 1.0);
    float n_dot_h = clamp(dot(Nc, H), 0.0, 1.0);
    float rough = max(s.clearcoat_roughness, MIN_ROUGHNESS);
    float a = rough * rough;
    float lobe = (1.0 - s.coat_below) * d_ggx(n_dot_h, a) * v_smith_ggx_correlated(n_dot_v, n_dot_l, a) * n_dot_l;
    return vec3(n_dot_l > 0.0 ? lobe : 0.0);  // a select: H is NaN where L = -V
}
#endif
