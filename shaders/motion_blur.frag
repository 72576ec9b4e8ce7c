#version 430 core
// Motion blur as the reconstruction filter of McGuire, Hennessy, Bukowski and Osman, "A
// Reconstruction Filter for Plausible Motion Blur" (I3D 2012), on the linear HDR image.
//
// TILE_MAX finds the largest velocity in each 16 x 16 tile, NEIGHBOR_MAX the largest in the
// 3 x 3 tiles around, and GATHER samples each pixel along that velocity. The frame shows time T
// and the shutter was open over [T - S, T], so a pixel gathers from the points that are now
// ahead of it along their motion (they covered it earlier). Each sample counts by whether it
// is in front and blurs over the pixel (cone), is behind and seen through the pixel's own blur,
// or both blur alike (cylinders), with a soft depth comparison. Where nothing moves by half a
// pixel, the pixel is copied unchanged.

uniform vec2 u_viewport;
uniform float u_max_length;  // pixels


vec2 clamp_velocity(vec2 v) {
    float l = length(v);
    return l > u_max_length ? v * (u_max_length / l) : v;
}

#ifdef TILE_MAX
uniform sampler2D u_velocity;
out vec4 out_velocity;
void main() {
    ivec2 base = ivec2(gl_FragCoord.xy) * 16;
    ivec2 size = textureSize(u_velocity, 0);
    vec2 best = vec2(0.0);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) {
            ivec2 p = base + ivec2(x, y);
            if (p.x >= size.x || p.y >= size.y) continue;
            vec2 v = clamp_velocity(texelFetch(u_velocity, p, 0).rg);
            if (dot(v, v) > dot(best, best)) best = v;
        }
    out_velocity = vec4(best, 0.0, 0.0);
}
#endif

#ifdef NEIGHBOR_MAX
uniform sampler2D u_tiles;
out vec4 out_velocity;
void main() {
    ivec2 t = ivec2(gl_FragCoord.xy);
    ivec2 size = textureSize(u_tiles, 0);
    vec2 best = vec2(0.0);
    for (int y = -1; y <= 1; ++y)
        for (int x = -1; x <= 1; ++x) {
            vec2 v = texelFetch(u_tiles, clamp(t + ivec2(x, y), ivec2(0), size - 1), 0).rg;
            if (dot(v, v) > dot(best, best)) best = v;
        }
    out_velocity = vec4(best, 0.0, 0.0);
}
#endif

#ifdef GATHER
uniform sampler2D u_color;     // HDR
uniform sampler2D u_velocity;  // per pixel
uniform sampler2D u_neighbor;  // per tile: the largest velocity near it
uniform sampler2D u_depth;     // linear view depth
uniform int u_samples;
out vec4 out_color;

float soft_depth(float za, float zb) {  // 1 where a lies in front of (or at) b
    float extent = 0.02 * min(za, zb);
    return clamp(1.0 - (za - zb) / max(extent, 1e-30), 0.0, 1.0);
}

float cone(float dist, float speed) {
    return clamp(1.0 - dist / max(speed, 1e-4), 0.0, 1.0);
}

float cylinder(float dist, float speed) {
    return 1.0 - smoothstep(0.95 * speed, 1.05 * speed, dist);
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 centre = texelFetch(u_color, px, 0);
    vec2 vn = texelFetch(u_neighbor, px / 16, 0).rg;
    if (length(vn) < 0.5) { out_color = centre; return; }
    vec2 vx = clamp_velocity(texelFetch(u_velocity, px, 0).rg);
    float zx = texelFetch(u_depth, px, 0).r;
    zx = zx > 0.0 ? zx : 1e30;  // sky is infinitely far
    float speed_x = max(length(vx), 0.5);
    float weight = 1.0 / speed_x;
    vec3 sum = centre.rgb * weight;
    // A fixed jitter per pixel (interleaved gradient noise) so that the samples do not band.
    float jitter = fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056, 0.00583715)))) - 0.5;
    for (int i = 0; i < u_samples; ++i) {
        float t = (float(i) + 0.5 + jitter) / float(u_samples);
        vec2 q = gl_FragCoord.xy + vn * t;
        ivec2 qy = ivec2(clamp(q, vec2(0.0), u_viewport - 1.0));
        float dist = length(vn) * t;
        float zy = texelFetch(u_depth, qy, 0).r;
        zy = zy > 0.0 ? zy : 1e30;
        vec2 vy = clamp_velocity(texelFetch(u_velocity, qy, 0).rg);
        float speed_y = max(length(vy), 0.5);
        float f = soft_depth(zy, zx);  // the sample is in front
        float b = soft_depth(zx, zy);  // the pixel is in front
        float w = f * cone(dist, speed_y) + b * cone(dist, speed_x) + cylinder(dist, speed_y) * cylinder(dist, speed_x) * 2.0;
        weight += w;
        sum += w * texelFetch(u_color, qy, 0).rgb;
    }
    out_color = vec4(sum / weight, centre.a);
}
#endif
