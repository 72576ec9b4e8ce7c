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
uniform sampler2D u_env_specular;  // octahedral, GGX-prefiltered by roughness (viewer/render/lighting/ibl.py: level_roughness)
uniform sampler2D u_env_irradiance;  // octahedral, irradiance / pi (shaders/ibl_irradiance.comp)
uniform float u_env_max_lod;
uniform float u_env_scale;      // the environment's intensity (the map is kept without it)
#ifdef MAT_CLEARCOAT
uniform sampler2D u_env_specular_coat;  // the same map, bilinear in the nearest level (half a trilinear fetch)
#endif
#endif
#ifdef ENV_SAMPLED  // still frames: the specular lobe sampled, not the split sum
#include "common/equirect.glsl"
#include "common/sequences.glsl"
#include "common/environment_sampled.glsl"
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

#ifdef ENV_MAP
// A prefiltered map (the specular one, through one sampler or another) around R, at the level of
// a perceptual roughness.
vec3 prefiltered_radiance(sampler2D map, vec3 R, float roughness) {
    float t = (roughness - MIN_ROUGHNESS) / (1.0 - MIN_ROUGHNESS);
    float lod = u_env_max_lod * t * (2.0 - t);
#ifdef ENV_ROTATED
    R = u_env_rotation * R;
#endif
    return textureLod(map, env_oct_uv(R), lod).rgb * u_env_scale;
}
#endif

// Prefiltered radiance around the mirror direction R for a perceptual roughness.
vec3 env_radiance(vec3 R, float roughness) {
#ifdef ENV_MAP
    return prefiltered_radiance(u_env_specular, R, roughness);
#else
    return u_ambient;
#endif
}

#ifdef MAT_CLEARCOAT
// The coat's reflection: the nearest prefiltered level, not a blend of two: half a trilinear fetch
// (in bench materials' frame filled by a clearcoat, 0.07 of the plain frame's lighting). A coat
// smoother than about 0.07 reads level 0 either way; a rougher one, or one whose roughness varies
// across a texture, steps between levels (its error: the clearcoat row of bench materials).
vec3 coat_env_radiance(vec3 R, float roughness) {
#ifdef ENV_MAP
    return prefiltered_radiance(u_env_specular_coat, R, roughness);
#else
    return u_ambient;
#endif
}
#endif

#ifdef MAT_ANISOTROPY
// A stretched lobe seen in the environment: four fetches along the stretch, at the quartile
// midpoints of the GGX slope distribution's marginal along T (density (1 + x^2/at^2)^(-3/2),
// quantile x = at u / sqrt(1 - u^2)), each prefiltered at the lobe's width across it. Against
// Monte Carlo in the studio environment (bench materials): p99 0.23 on the anisotropic spheres,
// where the isotropic ones' split sum alone errs by 0.15; one fetch along a bent normal (the
// extension's implementation notes) gave 0.75, the unbent mirror direction 0.25, and eight or
// twelve taps gained under 0.02.
const int ANISO_TAPS = 4;

vec3 aniso_environment_radiance(Surface s, vec3 N, vec3 V) {
    float rough = max(s.roughness, MIN_ROUGHNESS);
    float a = rough * rough;
    float at = mix(a, 1.0, s.anisotropy * s.anisotropy);
    float stretch = sqrt(max(at * at - a * a, 0.0));  // the prefiltered level already spreads by alpha
    vec3 sum = vec3(0.0);
    for (int k = 0; k < ANISO_TAPS; ++k) {
        float u = (2.0 * float(k) + 1.0) / float(ANISO_TAPS) - 1.0;
        vec3 m = normalize(N + stretch * u * inversesqrt(1.0 - u * u) * s.anisotropy_direction);
        sum += env_radiance(reflect(-V, m), rough);
    }
    return sum / float(ANISO_TAPS);
}
#endif

// The split sum's lobes at a surface: the single- and multiple-scattering specular energy, and
// what they leave the diffuse (`left`, so that k_d = c_diff * left). Transmission takes its light
// from the same `left` (common/transmission.glsl): the reflected and the transmitted light share
// one Fresnel, and add up to what arrives (the transmission furnace).
struct EnvLobes {
    float rough;
    vec3 fss_ess;
    vec3 fms_ems;
    vec3 left;
};

EnvLobes env_lobes(Surface s, vec3 N, vec3 V) {
    float n_dot_v = clamp(dot(N, V), 1e-4, 1.0);
    float rough = max(s.roughness, MIN_ROUGHNESS);
#ifdef MAT_ANISOTROPY
    rough = aniso_environment_roughness(s, rough);
#endif
    vec2 dfg = texture(u_dfg, vec2(n_dot_v, rough)).rg;
    float e_ss = dfg.x + dfg.y;                       // single-scattering energy for F0 = 1
#ifdef MAT_LAYERED_BASE
    // The dielectric's and the metal's split sums apart (KHR_materials_specular's F0 and F90, the
    // film's Fresnel at the view where there is one), mixed by metallic as the BRDF mixes them.
    vec3 dielectric_ss = s.specular_f0 * dfg.x + s.specular_f90 * dfg.y;
    vec3 metal_ss = s.base_color * dfg.x + dfg.y;
#ifdef MAT_IRIDESCENCE
    dielectric_ss = mix(dielectric_ss, film_fresnel(s.iridescence_ior, s.iridescence_thickness, s.specular_f0, n_dot_v)
                                       * s.specular_f90 * e_ss, s.iridescence);
    metal_ss = mix(metal_ss, film_fresnel(s.iridescence_ior, s.iridescence_thickness, s.base_color, n_dot_v) * e_ss,
                   s.iridescence);
#endif
    vec3 fss_ess = mix(dielectric_ss, metal_ss, s.metallic);
    vec3 f0 = mix(s.specular_f0, s.base_color, s.metallic);
#else
    vec3 f0 = mix(vec3(0.04), s.base_color, s.metallic);
    vec3 fss_ess = f0 * dfg.x + dfg.y;
#endif
    vec3 f_avg = f0 + (1.0 - f0) / 21.0;
    vec3 fms_ems = fss_ess * f_avg / (1.0 - (1.0 - e_ss) * f_avg) * (1.0 - e_ss);
#ifdef MAT_LAYERED_BASE
    vec3 left = max(diffuse_left(s, dielectric_ss) - fms_ems, vec3(0.0));
#else
    vec3 left = max(1.0 - fss_ess - fms_ems, vec3(0.0));
#endif
    return EnvLobes(rough, fss_ess, fms_ems, left);
}

vec3 environment_light(Surface s, vec3 N, vec3 V, float ao) {
    EnvLobes lobes = env_lobes(s, N, V);
    float rough = lobes.rough;
    vec3 fss_ess = lobes.fss_ess, fms_ems = lobes.fms_ems;
    vec3 k_d = s.base_color * (1.0 - s.metallic) * lobes.left;
#ifdef TRANSMISSION
    k_d *= 1.0 - s.transmission;  // the rest of the diffuse is light through the surface
#endif
#ifdef MAT_DIFFUSE_TRANSMISSION
    // The diffuse part lit from behind: the irradiance of the other hemisphere, through c_dt.
    vec3 k_dt = (1.0 - s.metallic) * lobes.left * s.diffuse_transmission * s.diffuse_transmission_color;
#ifdef TRANSMISSION
    k_dt *= 1.0 - s.transmission;
#endif
    k_d *= 1.0 - s.diffuse_transmission;
#endif
    // The lobe's dominant direction leans from the mirror direction towards N as the lobe widens
    // (Lagarde and de Rousiers 2014): what the split sum's N = V = R prefilter misses. Against
    // the Monte Carlo reference it halves the p99 error in smooth skies (7 % -> 4.4 %).
    float a = rough * rough;
    vec3 R = normalize(mix(N, reflect(-V, N), (1.0 - a) * (sqrt(1.0 - a) + a)));
    vec3 irradiance = env_irradiance(N);
#ifdef MAT_ANISOTROPY
    vec3 specular_light = s.anisotropy > 0.0 ? aniso_environment_radiance(s, N, V) : env_radiance(R, rough);
#else
    vec3 specular_light = env_radiance(R, rough);
#endif
#if defined(ENV_SAMPLED) && !defined(MAT_LAYERED_BASE) && !defined(MAT_ANISOTROPY)
    // A still frame's share of the lobe integrated against the environment itself; the
    // multiple-scattering and diffuse terms stay the model's (they are smooth in the lobe).
    vec3 light = sampled_specular(N, V, rough, mix(vec3(0.04), s.base_color, s.metallic)) + (fms_ems + k_d) * irradiance;
#else
    vec3 light = fss_ess * specular_light + (fms_ems + k_d) * irradiance;
#endif
#ifdef MAT_DIFFUSE_TRANSMISSION
    light += k_dt * env_irradiance(-N);
#endif
#ifdef MAT_SHEEN
    // The Charlie lobe is broad: its environment light is taken as its albedo times the irradiance
    // (exact in a uniform environment; bench materials measures it against Monte Carlo).
    vec2 sheen_terms = s.sheen_view.rg;  // E(n.v) and the Lambertian base's term
    float kept = max(1.0 - max3(s.sheen_color) * sheen_terms.y, 0.0);
    light = light * kept + s.sheen_color * sheen_terms.x * irradiance;
#endif
#ifdef MAT_CLEARCOAT
    vec3 Nc = s.clearcoat_normal;
    float nc_dot_v = clamp(dot(Nc, V), 1e-4, 1.0);
    float coat_rough = max(s.clearcoat_roughness, MIN_ROUGHNESS);
    vec2 coat_dfg = textureLod(u_dfg, vec2(nc_dot_v, coat_rough), 0.0).rg;
    float below = s.coat_below;  // 1 - factor * F_c: the coat lobe is weighted by 1 - below
    light = light * below + (1.0 - below) * (coat_dfg.x + coat_dfg.y) * coat_env_radiance(reflect(-V, Nc), coat_rough);
#endif
#ifdef MAT_UNLIT
    light *= s.lit;
#endif
    return light * s.occlusion * ao;
}
