// KHR_materials_sheen: a Charlie-distribution lobe (Estevez and Kulla 2017) for cloth, with the
// visibility term the extension gives (its fitted Lambda), on top of the base. The base is scaled
// by one minus the sheen's directional albedo E, looked up in u_sheen_albedo (by cos theta and
// sheen roughness, computed in float64: viewer/render/lighting/sheen_table.py), so that the two together
// do not reflect more than comes in. The same fetch gives the visibility's Lambda, as
// q = 1 / (1 + Lambda): shading a light costs two fetches and one pow(). Compiled in where the
// scene has a sheen (MAT_SHEEN).

#ifdef MAT_SHEEN
uniform sampler2D u_sheen_albedo;  // r: E, g: what a Lambertian base loses, b: q; bilinear
const float MIN_SHEEN_ROUGHNESS = MIN_ROUGHNESS;  // as the base's (and the float64 reference's)

float max3(vec3 v) { return max(v.r, max(v.g, v.b)); }

float d_charlie(float n_dot_h, float a) {
    float inv = 1.0 / a;
    float sin2 = max(1.0 - n_dot_h * n_dot_h, 0.0);
    return (2.0 + inv) * pow(sin2, 0.5 * inv) / (2.0 * PI);
}

// The table at a cosine (E, the Lambertian term, q). Under environment light, E(n.v) and the
// Lambertian term: the cosine-weighted mean of max(E(v), E(l)) over light directions, so that
// 1 - max3(colour) * that is what a Lambertian base keeps (exact for one, and the extension's
// reciprocal scaling integrated, which 1 - E(n.v) alone is not). The table's columns hold
// cos theta = i / (size - 1), grazing and normal at its ends.
vec3 sheen_lookup(float cos_theta, float roughness) {
    float size = float(textureSize(u_sheen_albedo, 0).x);
    float u = (clamp(cos_theta, 0.0, 1.0) * (size - 1.0) + 0.5) / size;
    return textureLod(u_sheen_albedo, vec2(u, max(roughness, MIN_SHEEN_ROUGHNESS)), 0.0).rgb;
}

// What the base keeps under the sheen for a view and a light direction (the extension's albedo
// scaling, the smaller of the two), from the table at each: sv, sl. (The extension's fitted
// Lambda lets E exceed 1 at grazing views of a smooth sheen: the base keeps nothing there, never less.)
float sheen_scaling(Surface s, vec3 sv, vec3 sl) {
    return max(1.0 - max3(s.sheen_color) * max(sv.r, sl.r), 0.0);
}

// The lobe times cos theta_l: D V n.l with V = q_v q_l / (q_v + q_l - q_v q_l) / (4 n.v n.l),
// the extension's 1 / ((1 + Lambda_v + Lambda_l) 4 n.v n.l) written in q (n.l cancels).
vec3 sheen_brdf_cos(Surface s, float n_dot_v, float n_dot_h, vec3 sv, vec3 sl) {
    float r = max(s.sheen_roughness, MIN_SHEEN_ROUGHNESS);
    float qq = sv.b * sl.b;
    float vis = qq / (max(sv.b + sl.b - qq, 1e-30) * 4.0 * n_dot_v);
    return s.sheen_color * d_charlie(n_dot_h, r * r) * vis;
}
#endif
