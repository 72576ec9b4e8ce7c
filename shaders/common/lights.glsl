// Punctual lights as KHR_lights_punctual defines them: inverse-square falloff windowed to reach
// exactly zero at the light's range, and the spec's smooth cone for spot lights. The same
// record is used by the light volumes (as instance attributes), the forward pass (SSBO) and
// the tiled pass, so that every technique computes the same number.

#include "common/light_record.glsl"

uniform float u_hdr_clamp;
uniform sampler2D u_ao;        // the AO lighting uses (white when AO is off)
uniform float u_ao_strength;   // ssao.intensity: 1 - strength x occlusion

float ambient_occlusion(vec2 frag_xy, vec2 viewport) {
    float ao = texture(u_ao, frag_xy / viewport).r;
    return clamp(1.0 - u_ao_strength * (1.0 - ao), 0.0, 1.0);
}

float range_attenuation(float dist, float range, float min_dist) {
    float r = dist / range;
    float window = clamp(1.0 - r * r * r * r, 0.0, 1.0);
    float d = max(dist, min_dist);
    return window / (d * d);
}

vec3 light_radiance(PunctualLight light, vec3 P, out vec3 L) {
    vec3 to_light = light.pos_range.xyz - P;
    float dist = length(to_light);
    L = dist > 0.0 ? to_light / dist : vec3(0.0, 1.0, 0.0);
    float att = range_attenuation(dist, light.pos_range.w, light.spot_offset.y);
    if (light.color_type.w > 0.5) {
        float cd = dot(light.dir_scale.xyz, -L);
        float cone = clamp(cd * light.dir_scale.w + light.spot_offset.x, 0.0, 1.0);
        att *= cone * cone;
    }
    return light.color_type.rgb * att;
}

// Whether the light can reach P at all (inside its range, and its cone for a spot): a cheap
// test that lets the volume pass skip the G-buffer reads of pixels it only covers on screen.
bool light_reaches(PunctualLight light, vec3 P) {
    vec3 d = P - light.pos_range.xyz;
    float r = light.pos_range.w;
    if (dot(d, d) >= r * r) return false;
    if (light.color_type.w < 0.5) return true;
    float len = length(d);
    return len == 0.0 || dot(light.dir_scale.xyz, d / len) * light.dir_scale.w + light.spot_offset.x > 0.0;
}

vec3 shade_punctual(PunctualLight light, Surface s, vec3 P, vec3 N, vec3 V) {
    vec3 L;
    vec3 radiance = light_radiance(light, P, L);
    if (max(radiance.r, max(radiance.g, radiance.b)) <= 0.0) return vec3(0.0);
    // Closer than the inverse-square clamp (range / 1000) the light counts as a small sphere
    // around the point: its direction turns towards the normal. Otherwise the direction to a
    // light lying on the surface would be rounding noise, and so would the result.
    float dist = length(light.pos_range.xyz - P);
    float min_dist = light.spot_offset.y;
    if (dist < min_dist) {
        vec3 bent = mix(N, L, dist / min_dist);
        L = dot(bent, bent) > 1e-12 ? normalize(bent) : N;
    }
    return finite_clamp(brdf_cos(s, N, V, L) * radiance, u_hdr_clamp);
}

// Directional lights and ambient, shaded in the screen pass (and by the forward pass).
const int MAX_DIRECTIONAL = 8;
uniform int u_dir_count;
uniform vec3 u_dir_direction[MAX_DIRECTIONAL];  // the way the light travels
uniform vec3 u_dir_radiance[MAX_DIRECTIONAL];   // colour * intensity
uniform vec3 u_ambient;                          // colour * intensity

uniform int u_shadow_light;                      // the one directional light with a shadow map

#include "common/shadows.glsl"

// P: camera-relative position, view_depth its depth along the view (for the shadow cascades).
vec3 shade_directional(Surface s, vec3 N, vec3 V, vec3 P, float view_depth) {
#ifdef SHADOWS
    // Computed once, outside the loop: on software GL a branch per light would not skip it.
#ifdef MAT_DIFFUSE_TRANSMISSION  // lit from behind: the normal offset goes to the light's side
    vec3 shadow_l = -u_dir_direction[u_shadow_light];
    float visibility = shadow_visibility(P, dot(N, shadow_l) < 0.0 ? -N : N, shadow_l, view_depth);
#else
    float visibility = shadow_visibility(P, N, -u_dir_direction[u_shadow_light], view_depth);
#endif
#endif
    vec3 sum = vec3(0.0);
    for (int i = 0; i < u_dir_count; ++i) {
        vec3 c = brdf_cos(s, N, V, -u_dir_direction[i]) * u_dir_radiance[i];
#ifdef SHADOWS
        c *= i == u_shadow_light ? visibility : 1.0;
#endif
        sum += c;
    }
    return sum;
}
