// Light from the environment (image-based lighting), for the screen pass and the forward and
// transparent passes. Needs common/lights.glsl (u_ambient) and common/brdf.glsl before it.
//
// Split sum (Karis 2013): specular = prefiltered radiance along R x (F0 A + B), with A, B from
// the BRDF table u_dfg; diffuse = an irradiance map (the cosine-weighted sum of the environment). Multiple scattering is
// compensated as Fdez-Aguera (2019) and Filament do: a white furnace returns exactly 1 for a
// white dielectric and for a white metal, at every roughness. Without ENV_MAP the environment
// is uniform, of radiance u_ambient, and needs no texture.

#include "common/octahedral.glsl"

uniform sampler2D u_dfg;        // (A, B) by (n.v, roughness), texel centres at (i + 0.5) / size
uniform mat3 u_env_rotation;    // world -> environment axes, compiled in only when turned (ENV_ROTATED)
#ifdef ENV_MAP
uniform sampler2D u_env_specular;  // octahedral, GGX-prefiltered by roughness (viewer/render/ibl.py: level_roughness)
uniform sampler2D u_env_irradiance;  // octahedral, irradiance / pi (shaders/ibl_irradiance.comp)
uniform float u_env_max_lod;
uniform float u_env_scale;      // the environment's intensity (the map is kept without it)
#endif

// Radiance reflected by a white Lambertian surface facing n: irradiance / pi.
vec3 env_irradiance(vec3 n) {
#ifdef ENV_MAP
#ifdef ENV_ROTATED
    n = u_env_rotation * n;
#endif
    return textureLod(u_env_irradiance, env_oct_uv(n), 0.0).rgb * u_env_scale;
#else
    return u_ambient;
#endif
}

// Prefiltered radiance around the mirror direction R for a perceptual roughness.
vec3 env_radiance(vec3 R, float roughness) {
#ifdef ENV_MAP
    float t = (roughness - MIN_ROUGHNESS) / (1.0 - MIN_ROUGHNESS);
    float lod = u_env_max_lod * t * (2.0 - t);
#ifdef ENV_ROTATED
    R = u_env_rotation * R;
#endif
    return textureLod(u_env_specular, env_oct_uv(R), lod).rgb * u_env_scale;
#else
    return u_ambient;
#endif
}

vec3 environment_light(Surface s, vec3 N, vec3 V, float ao) {
    float n_dot_v = clamp(dot(N, V), 1e-4, 1.0);
    float rough = max(s.roughness, MIN_ROUGHNESS);
    vec2 dfg = texture(u_dfg, vec2(n_dot_v, rough)).rg;
    vec3 f0 = mix(vec3(0.04), s.base_color, s.metallic);
    vec3 c_diff = s.base_color * (1.0 - s.metallic);
    float e_ss = dfg.x + dfg.y;                       // single-scattering energy for F0 = 1
    vec3 fss_ess = f0 * dfg.x + dfg.y;
    vec3 f_avg = f0 + (1.0 - f0) / 21.0;
    vec3 fms_ems = fss_ess * f_avg / (1.0 - (1.0 - e_ss) * f_avg) * (1.0 - e_ss);
    vec3 k_d = c_diff * max(1.0 - fss_ess - fms_ems, vec3(0.0));
    // The lobe's dominant direction leans from the mirror direction towards N as the lobe widens
    // (Lagarde and de Rousiers 2014): what the split sum's N = V = R prefilter misses. Against
    // the Monte Carlo reference it halves the p99 error in smooth skies (7 % -> 4.4 %).
    float a = rough * rough;
    vec3 R = normalize(mix(N, reflect(-V, N), (1.0 - a) * (sqrt(1.0 - a) + a)));
    vec3 light = fss_ess * env_radiance(R, rough) + (fms_ems + k_d) * env_irradiance(N);
    return light * s.occlusion * ao;
}
