#version 430 core
// Tiled deferred shading, step 2: every covered pixel is shaded by the lights binned into its
// tile's half of the depth range (light_tiles.comp), summed in light order in float32, and added
// to the HDR target.

#include "common/color.glsl"
#include "common/brdf.glsl"
#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "common/lights.glsl"
#include "common/gbuffer_read.glsl"

layout(std430, binding = 0) readonly buffer LightList { PunctualLight lights[]; };
layout(std430, binding = 1) readonly buffer TileLights { uint tile_lights[]; };
layout(std430, binding = 2) readonly buffer TileCounts { uint tile_counts[]; };

uniform int u_tiles_x;

out vec4 out_color;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float vdepth = texelFetch(gb_vdepth_tex, px, 0).r;
    if (vdepth <= 0.0) discard;
    uint tile = uint(px.y / 16) * uint(u_tiles_x) + uint(px.x / 16);
    uint half_ = vdepth < uintBitsToFloat(tile_counts[3u * tile + 2u]) ? 0u : 1u;  // the tile's near or far list
    uint n = tile_counts[3u * tile + half_];
    if (n == 0u) discard;
    uint base = (2u * tile + half_) * TILE_CAPACITY;
    Surface s = gbuffer_surface(px);
    vec3 P = reconstruct_position(gl_FragCoord.xy, vdepth);
    vec3 V = view_direction(P);
    surface_view(s, V);
    vec3 sum = vec3(0.0);
    for (uint k = 0u; k < n; ++k) {
        sum += shade_punctual(lights[tile_lights[base + k]], s, P, s.normal, V);
    }
    // u_ao is white unless ssao.direct asks AO to scale direct light.
#ifdef AO_DIRECT  // look-dev (ssao.direct): AO scales direct light too
    sum *= ambient_occlusion(gl_FragCoord.xy, u_viewport);
#endif
    out_color = vec4(finite_clamp(sum, u_hdr_clamp), 0.0);
}
