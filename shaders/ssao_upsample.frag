#version 430 core
// Reduced-resolution AO brought to every pixel of the frame (a joint bilateral upsample): of
// the four AO texels around the pixel, each counts by its bilinear weight and by how close the
// surface it stands for lies to this pixel's tangent plane (in units of R/8, as the blur weighs
// its taps), so occlusion does not bleed across depth edges. Where no texel lies on this
// surface, the one nearest its plane is taken. At full resolution it is the identity.

#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "gbuffer_samplers"
#include "common/ao.glsl"

uniform sampler2D u_ao;    // AO at u_scale of the frame
uniform ivec2 u_ao_size;

out float out_ao;

// The frame pixel an AO texel stands for (as frame_pixel() in common/ao.glsl).
vec2 texel_centre(vec2 a) {
    return floor((a + 0.5) / u_scale) + 0.5;
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float z0 = texelFetch(gb_vdepth_tex, px, 0).r;
    if (z0 <= 0.0) { out_ao = 1.0; return; }
    // In view space: positions are rays times depth, no rotation per tap.
    vec3 n0 = u_view_rot * decode_normal(texelFetch(gb_normal_tex, px, 0).rg) * (8.0 / u_radius);
    vec2 centre = vec2(px) + 0.5;
    float plane0 = dot(view_position(centre, z0), n0);
    vec2 a0 = floor(centre * u_scale - 0.5);
    vec2 c0 = texel_centre(a0), c1 = texel_centre(a0 + 1.0);
    vec2 f = clamp((centre - c0) / (c1 - c0), 0.0, 1.0);
    float sum = 0.0, weight = 0.0, best = -1.0, best_ao = 1.0;
    for (int k = 0; k < 4; ++k) {
        ivec2 o = ivec2(k & 1, k >> 1);
        ivec2 a = clamp(ivec2(a0) + o, ivec2(0), u_ao_size - 1);
        vec2 c = texel_centre(vec2(a));
        float z = texelFetch(gb_vdepth_tex, clamp(ivec2(c), ivec2(0), ivec2(u_viewport) - 1), 0).r;
        float plane = dot(view_position(c, z), n0) - plane0;
        float near_plane = z > 0.0 ? 1.0 / (1.0 + plane * plane) : 0.0;  // as exp(-plane^2), at less cost
        float ao = texelFetch(u_ao, a, 0).r;
        vec2 b = mix(1.0 - f, f, vec2(o));
        float w = b.x * b.y * near_plane;
        sum += ao * w;
        weight += w;
        if (near_plane > best) { best = near_plane; best_ao = ao; }
    }
    out_ao = weight > 1e-6 ? sum / weight : best_ao;
}
