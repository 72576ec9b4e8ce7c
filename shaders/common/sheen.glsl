// KHR_materials_sheen: a Charlie-distribution lobe (Estevez and Kulla 2017) for cloth, with the
// visibility term the extension gives (its fitted Lambda), on top of the base. The base is scaled
// by one minus the sheen's directional albedo E, looked up in u_sheen_albedo (by cos theta and
// sheen roughness, computed in float64: viewer/reference/material_brdf.py), so that the two
// together do not reflect more than comes in. Compiled in where the scene has a sheen (MAT_SHEEN).

#ifdef MAT_SHEEN
uniform sampler2D u_sheen_albedo;  // r: E, g: what a Lambertian base loses, by (cos theta, roughness); bilinear
const float MIN_SHEEN_ROUGHNESS = MIN_ROUGHNESS;  // as the base's (and the float64 reference's)

float d_charlie(float n_dot_h, float a) {
    float inv = 1.0 / a;
    float sin2 = max(1.0 - n_dot_h * n_dot_h, 0.0);
    return (2.0 + inv) * pow(sin2, 0.5 * inv) / (2.0 * PI);
}

// The extension's fit of Lambda for the Charlie distribution.
float sheen_l(float x, float a) {
    float t = (1.0 - a) * (1.0 - a);
    float p0 = mix(21.5473, 25.3245, t), p1 = mix(3.82987, 3.32435, t), p2 = mix(0.19823, 0.16801, t);
    float p3 = mix(-1.97760, -1.27393, t), p4 = mix(-4.32054, -4.85967, t);
    return p0 / (1.0 + p1 * pow(x, p2)) + p3 * x + p4;
}

// Lambda(c) = exp(l(c)) below c = 0.5, exp(2 l(0.5) - l(1 - c)) above: one l() of the nearer
// of c and 1 - c (a branch would evaluate both sides on llvmpipe; pow costs an exp2 and a log2).
float sheen_lambda(float c, float a, float l_half) {
    float lx = sheen_l(min(c, 1.0 - c), a);
    return exp(c < 0.5 ? lx : 2.0 * l_half - lx);
}

float v_sheen(float n_dot_v, float n_dot_l, float a) {
    float l_half = sheen_l(0.5, a);
    return 1.0 / ((1.0 + sheen_lambda(n_dot_v, a, l_half) + sheen_lambda(n_dot_l, a, l_half)) * (4.0 * n_dot_v * n_dot_l));
}

float sheen_albedo(float n_dot_v, float roughness) {
    return texture(u_sheen_albedo, vec2(n_dot_v, max(roughness, MIN_SHEEN_ROUGHNESS))).r;
}

// Under environment light, one fetch: E(n.v), and the cosine-weighted mean of max(E(v), E(l))
// over light directions, so that 1 - max3(colour) * that is what a Lambertian base keeps (exact
// for one, and the extension's reciprocal scaling integrated, which 1 - E(n.v) alone is not).
vec2 sheen_environment_terms(float n_dot_v, float roughness) {
    return texture(u_sheen_albedo, vec2(n_dot_v, max(roughness, MIN_SHEEN_ROUGHNESS))).rg;
}

float max3(vec3 v) { return max(v.r, max(v.g, v.b)); }

// What the base keeps under the sheen for a view and a light direction (the extension's
// albedo scaling, the smaller of the two).
// (The extension's fitted Lambda lets E exceed 1 at grazing views of a smooth sheen: the base
// keeps nothing there, never less.)
float sheen_scaling(Surface s, float n_dot_v, float n_dot_l) {
    float m = max3(s.sheen_color);
    return max(min(1.0 - m * sheen_albedo(n_dot_v, s.sheen_roughness), 1.0 - m * sheen_albedo(n_dot_l, s.sheen_roughness)), 0.0);
}

vec3 sheen_brdf_cos(Surface s, float n_dot_v, float n_dot_l, float n_dot_h) {
    float r = max(s.sheen_roughness, MIN_SHEEN_ROUGHNESS);
    float a = r * r;
    return s.sheen_color * d_charlie(n_dot_h, a) * v_sheen(n_dot_v, n_dot_l, a) * n_dot_l;
}
#endif
