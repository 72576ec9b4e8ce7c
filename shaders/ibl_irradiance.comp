#version 430 core
// Diffuse irradiance for image-based lighting: for each texel of a small octahedral map
// (common/octahedral.glsl), the environment's radiance summed against the clamped cosine over a
// 128 x 64 grid of directions (read from the solid-angle-weighted mip about that size, so a
// smaller map, down to 1 x 1, is read bilinearly), times each cell's solid angle, over pi: the
// radiance a white Lambertian surface facing that way reflects. Runs once per environment.

layout(local_size_x = 8, local_size_y = 8) in;

#include "common/equirect.glsl"
#include "common/octahedral.glsl"

layout(rgba16f) writeonly uniform image2D u_out;
uniform sampler2D u_source;  // the environment with its mip chain
uniform float u_lod;         // the mip about as wide as the grid
uniform ivec2 u_grid;        // the directions summed over (equirectangular cells)
uniform ivec2 u_out_size;

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= u_out_size.x || px.y >= u_out_size.y) return;
    vec3 N = env_oct_direction((vec2(px) + 0.5) / vec2(u_out_size));
    ivec2 size = u_grid;
    float dphi = 2.0 * EQ_PI / float(size.x);
    vec3 sum = vec3(0.0);
    for (int y = 0; y < size.y; ++y) {
        float t0 = float(y) / float(size.y) * EQ_PI;
        float t1 = float(y + 1) / float(size.y) * EQ_PI;
        float solid_angle = (cos(t0) - cos(t1)) * dphi;
        for (int x = 0; x < size.x; ++x) {
            vec2 uv = (vec2(x, y) + 0.5) / vec2(size);
            vec3 d = equirect_direction(uv);
            sum += textureLod(u_source, uv, u_lod).rgb * (max(dot(N, d), 0.0) * solid_angle);
        }
    }
    imageStore(u_out, px, vec4(sum / EQ_PI, 1.0));
}
