#version 430 core
// Alpha-BLEND surfaces, forward-shaded after the deferred composite and blended `over` it with
// premultiplied alpha (viewer/render/passes/transparent.py); and, with TRANSMISSION, transmissive
// surfaces, opaque in alpha, that look through the copy of the opaque frame (common/transmission.glsl). Same material code, BRDF and light
// records as every other path. Point and spot lights come from
//   TILE_LISTS: the fragment's tile list built by light_tiles.comp for transparent surfaces;
//   ALL_LIGHTS: every light (lighting.technique = forward, the reference);
//   neither: none (the scene has no point or spot lights, or they are off).

#include "common/color.glsl"
#include "common/brdf.glsl"
#include "common/camera.glsl"
#include "common/lights.glsl"
#include "common/environment.glsl"
#include "common/material.glsl"
#ifdef TRANSMISSION
#include "common/transmission.glsl"
#endif

#if defined(TILE_LISTS) || defined(ALL_LIGHTS)
layout(std430, binding = 0) readonly buffer LightList { PunctualLight lights[]; };
#endif
#ifdef TILE_LISTS
layout(std430, binding = 3) readonly buffer TransparentLights { uint transparent_lights[]; };
layout(std430, binding = 4) readonly buffer TransparentCounts { uint transparent_counts[]; };
uniform int u_tiles_x;
#endif
#ifdef ALL_LIGHTS
uniform int u_light_count;
#endif
uniform bool u_use_ambient;
uniform bool u_use_directional;

out vec4 out_color;

void main() {
    Surface s = sample_material();
    vec3 P = v_position;
    vec3 V = view_direction(P);
    surface_view(s, V);
    vec3 N = s.normal;
    vec3 color = finite_clamp(surface_emission(s, V), 65504.0);
    if (u_use_ambient) color += environment_light(s, N, V, 1.0);
    if (u_use_directional) color += shade_directional(s, N, V, P, -(u_view_rot * P).z);
#ifdef TILE_LISTS
    ivec2 px = ivec2(gl_FragCoord.xy);
    uint tile = uint(px.y / 16) * uint(u_tiles_x) + uint(px.x / 16);
    uint n = transparent_counts[tile];
    uint base = tile * TILE_CAPACITY;
    for (uint k = 0u; k < n; ++k) color += shade_punctual(lights[transparent_lights[base + k]], s, P, N, V);
#endif
#ifdef ALL_LIGHTS
    for (int i = 0; i < u_light_count; ++i) color += shade_punctual(lights[i], s, P, N, V);
#endif
#ifdef TRANSMISSION
    color += transmission_light(s, N, V, P);
    if (alpha_discarded(s.alpha)) discard;  // MASK: cut out, else opaque (a transmissive surface is drawn here)
    float alpha = u_alpha_mode == 2 ? clamp(s.alpha, 0.0, 1.0) : 1.0;
#else
    float alpha = clamp(s.alpha, 0.0, 1.0);
#endif
    out_color = vec4(finite_clamp(color, u_hdr_clamp) * alpha, alpha);
}
