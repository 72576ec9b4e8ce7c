// The BRDF of glTF 2.0 (Appendix B): Lambert diffuse, GGX distribution, height-correlated
// Smith visibility and Schlick Fresnel, mixed by metallic.

const float PI = 3.14159265358979;
const float MIN_ROUGHNESS = 0.03;  // a perfect mirror turns a point light into an infinite spike

struct Surface {
    vec3 base_color;
    float alpha;
    float metallic;
    float roughness;
    float occlusion;
    vec3 emissive;
    vec3 normal;
};

float d_ggx(float n_dot_h, float a) {
    float a2 = a * a;
    float d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

float v_smith_ggx_correlated(float n_dot_v, float n_dot_l, float a) {
    float a2 = a * a;
    float gv = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
    float gl = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
    float s = gv + gl;
    return s > 0.0 ? 0.5 / s : 0.0;
}

float pow5(float x) {  // pow() costs an exp2 and a log2 per call on llvmpipe; this is 3 multiplies
    float x2 = x * x;
    return x2 * x2 * x;
}

vec3 f_schlick(vec3 f0, float v_dot_h) {
    return f0 + (1.0 - f0) * pow5(1.0 - clamp(v_dot_h, 0.0, 1.0));
}

// BRDF times cos(theta_l) for light arriving from direction L.
vec3 brdf_cos(Surface s, vec3 N, vec3 V, vec3 L) {
    float n_dot_l = dot(N, L);
    if (n_dot_l <= 0.0) return vec3(0.0);
    float n_dot_v = clamp(dot(N, V), 1e-4, 1.0);
    vec3 H = normalize(L + V);
    float n_dot_h = clamp(dot(N, H), 0.0, 1.0);
    float v_dot_h = clamp(dot(V, H), 0.0, 1.0);
    float rough = max(s.roughness, MIN_ROUGHNESS);
    float a = rough * rough;
    vec3 f0 = mix(vec3(0.04), s.base_color, s.metallic);
    vec3 F = f_schlick(f0, v_dot_h);
    vec3 c_diff = mix(s.base_color, vec3(0.0), s.metallic);
    vec3 diffuse = (1.0 - F) * c_diff / PI;
    vec3 specular = F * d_ggx(n_dot_h, a) * v_smith_ggx_correlated(n_dot_v, n_dot_l, a);
    return (diffuse + specular) * n_dot_l;
}
