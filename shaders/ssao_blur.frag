#version 430 core
// Depth- and normal-aware (bilateral) blur of the raw AO, separable, 4 taps per direction
// (offsets -2..1): two passes average each 4x4 tile of the noise pattern exactly. A tap counts
// by how close its surface point lies to the centre's tangent plane (in units of R/8, which
// holds at grazing angles where depth itself changes fast) and how alike the normals are, so
// occlusion does not bleed across depth edges or creases.

#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "gbuffer_samplers"
#include "common/ao.glsl"

uniform sampler2D u_ao;
uniform ivec2 u_direction;   // (1, 0) then (0, 1)
uniform ivec2 u_ao_size;

out float out_ao;

void main() {
    ivec2 apx = ivec2(gl_FragCoord.xy);
    ivec2 px = frame_pixel();
    vec4 p0 = surface_at(vec2(px));
    if (p0.w <= 0.0) { out_ao = 1.0; return; }
    vec3 n0 = decode_normal(texelFetch(gb_normal_tex, px, 0).rg);
    float inv_tolerance = 8.0 / u_radius;  // plane distance tolerance R/8
    float sum = 0.0;
    float weight = 0.0;
    for (int k = -2; k <= 1; ++k) {
        ivec2 a = clamp(apx + u_direction * k, ivec2(0), u_ao_size - 1);
        ivec2 f = clamp(ivec2(floor((vec2(a) + 0.5) / u_scale)), ivec2(0), ivec2(u_viewport) - 1);
        vec4 p = surface_at(vec2(f));
        if (p.w <= 0.0) continue;
        vec3 n = decode_normal(texelFetch(gb_normal_tex, f, 0).rg);
        float plane = dot(p.xyz - p0.xyz, n0) * inv_tolerance;
        float c = max(dot(n, n0), 0.0);
        c *= c;
        c *= c;
        float w = exp(-plane * plane) * c * c;  // cos^8 of the angle between the normals
        sum += texelFetch(u_ao, a, 0).r * w;
        weight += w;
    }
    out_ao = weight > 0.0 ? sum / weight : texelFetch(u_ao, apx, 0).r;
}
