#version 430 core
// Prefiltered GGX specular for image-based lighting (split sum, Karis 2013): one mip level of
// an octahedral map (common/octahedral.glsl) per call, for the roughness of that level, with
// N = V = R, from the equirectangular source.
// Filtered importance sampling (Krivanek and Colbert 2007): each GGX sample reads the source's
// mip whose texels are about as large as the sample's share of the lobe, so a single bright
// texel (a sun) is spread over the lobe instead of turning into fireflies. The source's mips
// are solid-angle weighted (viewer/scene/environment.py: solid_angle_mips). Runs once per
// environment (viewer/render/passes/environment.py).

layout(local_size_x = 8, local_size_y = 8) in;

#include "common/equirect.glsl"
#include "common/octahedral.glsl"
#include "common/sequences.glsl"

layout(rgba32f) writeonly uniform image2D u_out;
uniform sampler2D u_source;     // the environment, with a full mip chain
uniform ivec2 u_out_size;
uniform float u_roughness;      // perceptual; the GGX alpha is its square
uniform int u_samples;
uniform float u_source_texels;  // width x height of the source's level 0
uniform float u_footprint_lod;  // log2(source width / output width): the output texel's own footprint

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (px.x >= u_out_size.x || px.y >= u_out_size.y) return;
    vec3 N = env_oct_direction((vec2(px) + 0.5) / vec2(u_out_size));
    vec3 up = abs(N.y) < 0.999 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 T = normalize(cross(up, N));
    vec3 B = cross(N, T);
    float a = max(u_roughness, 0.03);
    a *= a;
    float a2 = a * a;
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    uint n = uint(u_samples);
    for (uint i = 0u; i < n; ++i) {
        vec2 xi = hammersley(i, n);
        float phi = 2.0 * EQ_PI * xi.y;
        float cos_h = sqrt((1.0 - xi.x) / (1.0 + (a2 - 1.0) * xi.x));
        float sin_h = sqrt(max(1.0 - cos_h * cos_h, 0.0));
        vec3 H = T * (sin_h * cos(phi)) + B * (sin_h * sin(phi)) + N * cos_h;
        vec3 L = 2.0 * dot(N, H) * H - N;
        float n_dot_l = dot(N, L);
        if (n_dot_l <= 0.0) continue;
        // pdf of L with N = V: D(h) / 4; the sample covers 1 / (n pdf) of the sphere.
        float d = cos_h * cos_h * (a2 - 1.0) + 1.0;
        float pdf = a2 / (EQ_PI * d * d) * 0.25;
        float sample_solid_angle = 1.0 / (float(n) * pdf + 1e-30);
        // A source texel's extent in elevation, squared: the mips blur both axes alike, and near
        // the poles a texel is narrower in azimuth than that, never wider.
        float texel_solid_angle = 2.0 * EQ_PI * EQ_PI / u_source_texels;
        float lod = max(0.5 * log2(sample_solid_angle / texel_solid_angle) + 1.0, u_footprint_lod);
        sum += textureLod(u_source, equirect_uv(L), lod).rgb * n_dot_l;
        weight += n_dot_l;
    }
    imageStore(u_out, px, vec4(sum / max(weight, 1e-30), 1.0));
}
