#version 430 core
// Classic hemisphere SSAO (Crytek 2007, as in LearnOpenGL's tutorial), measured against the
// ray-traced integral of common/ao.glsl.
//
// A kernel of sample vectors is placed around the point: each vector is flipped into the
// half-space above the point by the sign of its dot product with the normal, scaled by R, and
// rotated about the normal by a 4x4 noise texture. Each sample is projected to the screen; it
// is occluded when the surface there lies in front of it. An occluder counts with W(d/R),
// d its distance from the point, which is also the range check: geometry farther than R
// (the wall behind a silhouette) adds nothing, so there are no halos. An occluder must rise
// above the tangent plane by `bias` R, which keeps flat surfaces free of acne at any angle.
// Off-screen samples and samples on the sky never occlude.
//
// Sample radii follow the density 2t on [0, 1] (t = sqrt(u)), and directions are cosine
// distributed: along a direction whose first hit is at d, a share 1 - (d/R)^2 of the samples
// then lies behind the hit, so that the kernel itself carries the cosine and most of W.

#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "gbuffer_samplers"
#include "common/ao.glsl"

const int MAX_SAMPLES = 64;
uniform vec4 u_kernel[MAX_SAMPLES];  // xyz: unit direction about +z, w: radius fraction
uniform int u_samples;
uniform float u_bias;
uniform vec2 u_frame_offset;  // per frame of a still image or TAA: the noise shifted (R2 sequence)
uniform sampler2D u_noise;           // 4x4, r: rotation angle / 2pi, g: unused here

out float out_ao;

void main() {
    ivec2 px = frame_pixel();
    vec4 here = surface_at(vec2(px));
    if (here.w <= 0.0) { out_ao = 1.0; return; }
    vec3 P = here.xyz;
    vec3 N = decode_normal(texelFetch(gb_normal_tex, px, 0).rg);
    vec3 Ng = geometric_normal(px, P);
    if (dot(Ng, Ng) == 0.0) Ng = N;
    float angle = 6.28318530718 * fract(texelFetch(u_noise, ivec2(gl_FragCoord.xy) & 3, 0).r + u_frame_offset.x);
    vec3 helper = abs(N.x) < 0.9 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0);
    vec3 T0 = normalize(cross(helper, N));
    vec3 B0 = cross(N, T0);
    vec3 T = T0 * cos(angle) + B0 * sin(angle);
    vec3 B = cross(N, T);
    float occlusion = 0.0;
    for (int i = 0; i < u_samples; ++i) {
        vec3 v = T * u_kernel[i].x + B * u_kernel[i].y + N * u_kernel[i].z;
        v *= sign(dot(v, N)) == 0.0 ? 1.0 : sign(dot(v, N));  // into the upper half-space
        vec3 Q = P + v * (u_radius * u_kernel[i].w);
        vec3 q = project_to_pixel(Q);
        if (q.z <= 0.0 || !on_screen(q.xy)) continue;
        vec4 s = surface_at(q.xy);
        if (s.w <= 0.0 || s.w >= q.z) continue;  // sky, or the sample is in front of the surface
        if (q.z - s.w > u_radius) continue;  // range check: a surface more than R in front is another object
        vec3 D = s.xyz - P;
        if (dot(D, Ng) <= u_bias * u_radius) continue;  // the surface's own plane
        occlusion += 1.0;  // W is in the kernel's radius distribution (see above)
    }
    out_ao = final_ao(1.0 - occlusion / float(max(u_samples, 1)));
}
