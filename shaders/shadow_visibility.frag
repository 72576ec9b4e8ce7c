#version 430 core
// The key directional light's visibility at every covered pixel (the `shadow` view): the same
// lookup the lighting passes make (common/shadows.glsl), 1 where nothing is covered.

#include "common/color.glsl"
#include "common/brdf.glsl"
#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "common/lights.glsl"
#include "common/gbuffer_read.glsl"

out float out_visibility;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float vdepth = texelFetch(gb_vdepth_tex, px, 0).r;
    vec3 N = decode_normal(texelFetch(gb_normal_tex, px, 0).rg);
    vec3 P = reconstruct_position(gl_FragCoord.xy, vdepth);
    float v = shadow_visibility(P, N, -u_dir_direction[u_shadow_light], vdepth);
    out_visibility = vdepth > 0.0 ? v : 1.0;
}
