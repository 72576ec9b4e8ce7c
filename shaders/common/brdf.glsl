// The BRDF of glTF 2.0 (Appendix B): Lambert diffuse, GGX distribution, height-correlated
// Smith visibility and Schlick Fresnel, mixed by metallic; and the material extensions on top,
// each compiled in only where the scene uses it (MAT_* defines, from the frame plan's traits):
// specular and ior (MAT_SPECULAR: the dielectric's F0 and F90), iridescence, anisotropy, sheen,
// clearcoat (one file each in common/), unlit (MAT_UNLIT: s.lit = 0, the base colour alone).
// Without MAT_* defines the arithmetic is the core BRDF's, unchanged.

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
    // Material extensions (neutral where a material has none; read only where compiled in):
    float lit;                   // 0 for KHR_materials_unlit
    vec3 specular_f0;            // the dielectric's F0 (ior, specular colour and factor; spec-gloss's specular)
    float specular_f90;          // the dielectric's F90 (specular factor)
    float diffuse_per_channel;   // 1 for specular-glossiness: the diffuse weighted by 1 - F per channel, not 1 - max(F)
    float clearcoat;
    float clearcoat_roughness;
    vec3 clearcoat_normal;
    vec3 sheen_color;
    float sheen_roughness;
    float iridescence;
    float iridescence_thickness;  // nm
    float iridescence_ior;
    float anisotropy;
    vec3 anisotropy_direction;    // world space, in the tangent plane
    float transmission;           // KHR_materials_transmission: the part of the diffuse that goes through
    float thickness;              // KHR_materials_volume, in the mesh's units (0: thin-walled)
    float diffuse_transmission;   // KHR_materials_diffuse_transmission: the part of the diffuse lit from behind
    vec3 diffuse_transmission_color;
    // What depends on the view alone, made once per pixel by surface_view, not once per light:
    float coat_below;             // 1 - clearcoat * F_c(n_c . v): what reaches the eye from below the coat
    vec3 sheen_view;              // the sheen table at n . v (common/sheen.glsl)
};

// The material extensions at their neutral values.
void neutral_features(inout Surface s) {
    s.lit = 1.0;
    s.specular_f0 = vec3(0.04);
    s.specular_f90 = 1.0;
    s.diffuse_per_channel = 0.0;
    s.clearcoat = 0.0;
    s.clearcoat_roughness = 0.0;
    s.clearcoat_normal = s.normal;
    s.sheen_color = vec3(0.0);
    s.sheen_roughness = 0.0;
    s.iridescence = 0.0;
    s.iridescence_thickness = 0.0;
    s.iridescence_ior = 1.3;
    s.anisotropy = 0.0;
    s.anisotropy_direction = vec3(1.0, 0.0, 0.0);
    s.transmission = 0.0;
    s.thickness = 0.0;
    s.diffuse_transmission = 0.0;
    s.diffuse_transmission_color = vec3(1.0);
    s.coat_below = 1.0;
    s.sheen_view = vec3(0.0, 0.0, 1.0);
}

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

#include "common/clearcoat.glsl"
#include "common/sheen.glsl"
#include "common/anisotropy.glsl"
#include "common/iridescence.glsl"

// Every shading path calls this once it knows the view direction, before it lights the surface.
void surface_view(inout Surface s, vec3 V) {
#ifdef MAT_CLEARCOAT
    s.coat_below = coat_attenuation(s, V);
#endif
#ifdef MAT_SHEEN
    s.sheen_view = sheen_lookup(clamp(dot(s.normal, V), 1e-4, 1.0), s.sheen_roughness);
#endif
}

#if defined(MAT_SPECULAR) || defined(MAT_IRIDESCENCE) || defined(MAT_ANISOTROPY) || defined(MAT_DIFFUSE_TRANSMISSION)
#define MAT_LAYERED_BASE 1  // the base lobe as the extensions define it (below); else the core's
#endif

#ifdef MAT_LAYERED_BASE
// What a dielectric's Fresnel F leaves its diffuse: 1 - max(F) (KHR_materials_specular), or
// 1 - F per channel (the specular-glossiness BRDF, whose specular may be coloured).
vec3 diffuse_left(Surface s, vec3 F) {
    return mix(vec3(1.0 - max(F.r, max(F.g, F.b))), 1.0 - F, s.diffuse_per_channel);
}

// The dielectric's and the metal's Fresnel at the half vector, and how much the dielectric leaves
// its diffuse.
void base_fresnel(Surface s, float v_dot_h, float n_dot_v, out vec3 F, out vec3 diffuse_weight) {
    float p = pow5(1.0 - clamp(v_dot_h, 0.0, 1.0));
    vec3 dielectric = s.specular_f0 + (s.specular_f90 - s.specular_f0) * p;
    vec3 metal = s.base_color + (1.0 - s.base_color) * p;
#ifdef MAT_IRIDESCENCE  // the film's Fresnel, at the view angle, over each
    dielectric = mix(dielectric, film_fresnel(s.iridescence_ior, s.iridescence_thickness, s.specular_f0, n_dot_v)
                                 * s.specular_f90, s.iridescence);
    metal = mix(metal, film_fresnel(s.iridescence_ior, s.iridescence_thickness, s.base_color, n_dot_v), s.iridescence);
#endif
    F = mix(dielectric, metal, s.metallic);
    diffuse_weight = diffuse_left(s, dielectric);
}
#endif

#ifdef MAT_DIFFUSE_TRANSMISSION
// Light from behind a thin surface (n.l < 0), scattered through it: the diffuse BTDF,
// c_dt / pi, for the part of the diffuse the material transmits, after the interface's Fresnel
// at the light mirrored to the front (KHR_materials_diffuse_transmission).
vec3 diffuse_transmitted_cos(Surface s, vec3 N, vec3 V, vec3 L, float n_dot_l) {
    vec3 mirrored = L - 2.0 * n_dot_l * N;
    vec3 H = normalize(mirrored + V);
    vec3 F, diffuse_weight;
    base_fresnel(s, clamp(dot(V, H), 0.0, 1.0), clamp(dot(N, V), 1e-4, 1.0), F, diffuse_weight);
    float through = (1.0 - s.metallic) * s.diffuse_transmission;
#ifdef TRANSMISSION
    through *= 1.0 - s.transmission;
#endif
    return through * diffuse_weight * s.diffuse_transmission_color / PI * -n_dot_l;
}
#endif

// BRDF times cos(theta_l) for light arriving from direction L.
vec3 brdf_cos(Surface s, vec3 N, vec3 V, vec3 L) {
#ifdef MAT_UNLIT
    if (s.lit <= 0.0) return vec3(0.0);  // (a branch saves nothing on llvmpipe: the result is what matters)
#endif
    vec3 H = normalize(L + V);
#ifdef MAT_CLEARCOAT
    vec3 coat = coat_brdf_cos(s, V, L, H);
    float below = s.coat_below;
#endif
    float n_dot_l = dot(N, L);
#ifdef MAT_DIFFUSE_TRANSMISSION
    vec3 back = n_dot_l < 0.0 ? diffuse_transmitted_cos(s, N, V, L, n_dot_l) : vec3(0.0);
#ifdef MAT_SHEEN
    back *= sheen_scaling(s, s.sheen_view, sheen_lookup(clamp(-n_dot_l, 0.0, 1.0), s.sheen_roughness));
#endif
#ifdef MAT_CLEARCOAT
    if (n_dot_l <= 0.0) return coat + back * below;
#else
    if (n_dot_l <= 0.0) return back;
#endif
#else
#ifdef MAT_CLEARCOAT
    if (n_dot_l <= 0.0) return coat;
#else
    if (n_dot_l <= 0.0) return vec3(0.0);
#endif
#endif
    float n_dot_v = clamp(dot(N, V), 1e-4, 1.0);
    float n_dot_h = clamp(dot(N, H), 0.0, 1.0);
    float v_dot_h = clamp(dot(V, H), 0.0, 1.0);
    float rough = max(s.roughness, MIN_ROUGHNESS);
    float a = rough * rough;
#ifdef MAT_LAYERED_BASE
    vec3 F, diffuse_weight;
    base_fresnel(s, v_dot_h, n_dot_v, F, diffuse_weight);
    vec3 diffuse = (1.0 - s.metallic) * diffuse_weight * s.base_color / PI;
#ifdef TRANSMISSION
    diffuse *= 1.0 - s.transmission;  // the rest goes through (common/transmission.glsl)
#endif
#ifdef MAT_DIFFUSE_TRANSMISSION
    diffuse *= 1.0 - s.diffuse_transmission;  // the rest is lit from behind (diffuse_transmitted_cos)
#endif
#ifdef MAT_ANISOTROPY
    float dv = s.anisotropy > 0.0 ? aniso_dv(s, N, V, L, H, a, n_dot_v, n_dot_l, n_dot_h)
                                  : d_ggx(n_dot_h, a) * v_smith_ggx_correlated(n_dot_v, n_dot_l, a);
#else
    float dv = d_ggx(n_dot_h, a) * v_smith_ggx_correlated(n_dot_v, n_dot_l, a);
#endif
    vec3 result = (diffuse + F * dv) * n_dot_l;
#else
    vec3 f0 = mix(vec3(0.04), s.base_color, s.metallic);
    vec3 F = f_schlick(f0, v_dot_h);
    vec3 c_diff = mix(s.base_color, vec3(0.0), s.metallic);
    vec3 diffuse = (1.0 - F) * c_diff / PI;
#ifdef TRANSMISSION
    diffuse *= 1.0 - s.transmission;  // the rest goes through (common/transmission.glsl)
#endif
    vec3 specular = F * d_ggx(n_dot_h, a) * v_smith_ggx_correlated(n_dot_v, n_dot_l, a);
    vec3 result = (diffuse + specular) * n_dot_l;
#endif
#ifdef MAT_SHEEN
    vec3 sv = s.sheen_view, sl = sheen_lookup(n_dot_l, s.sheen_roughness);
    result = result * sheen_scaling(s, sv, sl) + sheen_brdf_cos(s, n_dot_v, n_dot_h, sv, sl);
#endif
#ifdef MAT_CLEARCOAT
    result = result * below + coat;
#endif
    return result;
}

// What a surface emits and, for an unlit one, shows of itself, as every shading pass adds it:
// emission is seen through a clearcoat; an unlit surface is its base colour (KHR_materials_unlit).
vec3 surface_emission(Surface s, vec3 V) {
    vec3 e = s.emissive;
#ifdef MAT_CLEARCOAT
    e *= s.coat_below;
#endif
#ifdef MAT_UNLIT
    e = mix(s.base_color, e, s.lit);
#endif
    return e;
}
