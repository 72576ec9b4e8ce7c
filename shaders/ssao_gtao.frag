#version 430 core
// Ground-truth-based ambient occlusion, after Jimenez, Wu, Pesce and Jarabo, "Practical
// Realtime Strategies for Accurate Indirect Occlusion" (SIGGRAPH 2016 course), with the slice
// set-up of Intel's XeGTAO (Ulrich, 2021).
//
// The hemisphere is cut into `u_slices` planes that contain the view vector. In each slice the
// depth buffer is marched outwards on both sides, and the cosine-weighted visible arc is
// integrated in closed form (projected normal included). Occlusion is weighted by distance
// with the reference's W(d/R) = 1 - (d/R)^2, step by step (see main). Samples off screen or on
// the sky are skipped, and the slice angle and step offsets are jittered by a 4x4 noise texture.

#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "gbuffer_samplers"
#include "common/ao.glsl"

const float PI = 3.14159265358979;
const float HALF_PI = 1.57079632679;

uniform int u_slices;
uniform int u_steps;
uniform float u_bias;
uniform vec2 u_frame_offset;  // per frame of a still image or TAA: the noise shifted (R2 sequence)
uniform sampler2D u_noise;  // 4x4, r: slice angle offset, g: step offset, both in [0, 1)
#ifdef SECOND_LAYER
uniform sampler2D u_vdepth2;  // the second depth layer (shaders/second_layer.frag), 0 = none
#endif
#ifdef GUARD_BAND
uniform sampler2D u_vdepth_guard;  // depth over the frame plus margins (shaders/ao_guard.frag)
uniform vec2 u_guard_margin;       // band pixel = frame pixel + margin

// A sample anywhere in the band: the frame's camera rebuilds it, its coordinates may lie off screen.
bool in_band(vec2 q) {
    return all(greaterThanEqual(q, -u_guard_margin)) && all(lessThan(q, u_viewport + u_guard_margin));
}

vec4 band_surface_at(vec2 q) {
    ivec2 b = ivec2(floor(q + u_guard_margin));
    float vd = texelFetch(u_vdepth_guard, b, 0).r;
    if (vd <= 0.0) return vec4(0.0);
    vec2 xy = vec2(b) + 0.5 - u_guard_margin;  // the frame coordinates of that band pixel's centre
    return vec4(reconstruct_position(xy, vd), vd);
}
#endif

out float out_ao;

// The nearest surface at a sample: the G-buffer's on screen (alpha-masked cut-outs included), the
// guard band's off screen.
vec4 first_surface_at(vec2 q) {
#ifdef GUARD_BAND
    return on_screen(q) ? surface_at(q) : band_surface_at(q);
#else
    return surface_at(q);
#endif
}

float fast_acos(float x) {
    return acos(clamp(x, -1.0, 1.0));
}

// Cosine-weighted visible arc between the view vector and horizon angle h, in a slice whose
// projected normal makes angle n with the view vector (Jimenez et al. 2016, eq. 10 halves).
float arc(float h, float n, float cos_n, float sin_n) {
    return 0.25 * (cos_n + 2.0 * h * sin_n - cos(2.0 * h - n));
}

void main() {
    ivec2 px = frame_pixel();
    vec2 centre = vec2(px) + 0.5;
    vec4 here = surface_at(centre);
    if (here.w <= 0.0) { out_ao = 1.0; return; }
    // Work in view space: slices are planes through the view vector.
    vec3 P = u_view_rot * here.xyz;
    vec3 N = u_view_rot * decode_normal(texelFetch(gb_normal_tex, px, 0).rg);
    vec3 Ng = geometric_normal(px, here.xyz);
    Ng = dot(Ng, Ng) > 0.0 ? u_view_rot * Ng : N;
    vec3 V = view_direction(P);
    float radius_px = u_radius * pixels_per_unit(here.w);
    if (radius_px < 1.0) { out_ao = 1.0; return; }  // R is below one pixel: the screen holds nothing to find
    vec2 noise = fract(texelFetch(u_noise, ivec2(gl_FragCoord.xy) & 3, 0).rg + u_frame_offset);

    // Per slice: the cosine-weighted visible arc (closed form, below) of the unoccluded hemisphere
    // minus what each step newly hides. March outwards; when a sample raises the horizon, the
    // directions between the old and the new horizon are hidden at about that sample's distance
    // d, and count with W(d/R). This is the reference integral, discretised on a height field.
    float visible = 0.0;
    float unoccluded = 0.0;
    for (int s = 0; s < u_slices; ++s) {
        float phi = (float(s) + noise.r) * PI / float(u_slices);
        vec2 omega = vec2(cos(phi), sin(phi));
        vec3 dir = vec3(omega, 0.0);
        vec3 ortho = dir - dot(dir, V) * V;
        vec3 axis = normalize(cross(ortho, V));
        vec3 proj_n = N - axis * dot(N, axis);
        float proj_len = length(proj_n);
        if (proj_len < 1e-6) continue;
        float cos_n = clamp(dot(proj_n, V) / proj_len, -1.0, 1.0);
        float n = sign(dot(ortho, proj_n)) * fast_acos(cos_n);
        float sin_n = sin(n);
        float open_arc = proj_len * (arc(n + HALF_PI, n, cos_n, sin_n) + arc(n - HALF_PI, n, cos_n, sin_n));
        float hidden = 0.0;
        for (int side = 0; side < 2; ++side) {
            float sgn = side == 0 ? 1.0 : -1.0;
            float h = n + sgn * HALF_PI;  // the tangent plane: nothing hidden yet
            for (int j = 0; j < u_steps; ++j) {
                float t = (float(j) + noise.g) / float(u_steps);
                vec2 q = centre + sgn * omega * max(t * radius_px, 1.0);
#ifdef GUARD_BAND
                if (!in_band(q)) break;
#else
                if (!on_screen(q)) break;
#endif
#ifdef SECOND_LAYER
                // Both layers at this step: the nearer first, then the surface it hides.
                float d2 = on_screen(q) ? texelFetch(u_vdepth2, ivec2(q), 0).r : 0.0;
                for (int layer = 0; layer < 2; ++layer) {
                    vec4 sp = layer == 0 ? first_surface_at(q)
                                         : (d2 > 0.0 && on_screen(q) ? vec4(reconstruct_position(floor(q) + 0.5, d2), d2) : vec4(0.0));
#else
                {
                    vec4 sp = first_surface_at(q);
#endif
                    if (sp.w <= 0.0) continue;
                    vec3 delta = u_view_rot * sp.xyz - P;
                    float dist = length(delta);
                    // The surface's own plane and what lies beyond R hide nothing.
                    if (dist >= u_radius || dot(delta, Ng) <= u_bias * u_radius) continue;
                    float hs = sgn * fast_acos(dot(delta / dist, V));
                    hs = n + clamp(hs - n, -HALF_PI, HALF_PI);
                    if (sgn * (h - hs) > 0.0) {
                        hidden += falloff(dist / u_radius) * proj_len * (arc(h, n, cos_n, sin_n) - arc(hs, n, cos_n, sin_n));
                        h = hs;
                    }
                }
            }
        }
        unoccluded += open_arc;
        visible += open_arc - hidden;
    }
    // Relative to the slices' own unoccluded arcs, so that a flat surface is exactly 1 for any
    // slice count.
    out_ao = final_ao(unoccluded > 0.0 ? visible / unoccluded : 1.0);
}
