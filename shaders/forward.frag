#version 430 core
// The forward reference: every fragment is shaded by every light in one pass, with the same
// material code, BRDF and light records as the deferred path. It is the oracle for the
// deferred lighting and the baseline of the light benchmarks.

#include "common/color.glsl"
#include "common/brdf.glsl"
#include "common/camera.glsl"
#include "common/lights.glsl"
#include "common/environment.glsl"
#include "common/material.glsl"

layout(std430, binding = 0) readonly buffer LightList { PunctualLight lights[]; };
uniform int u_light_count;
uniform bool u_use_ambient;
uniform bool u_use_directional;

out vec4 out_color;

void main() {
    Surface s = sample_material();
    if (alpha_discarded(s.alpha)) discard;
    vec3 P = v_position;
    vec3 V = view_direction(P);
    surface_view(s, V);
    vec3 N = s.normal;
    vec3 color = finite_clamp(surface_emission(s, V), 65504.0);
    if (u_use_ambient) color += environment_light(s, N, V, 1.0);
    if (u_use_directional) color += shade_directional(s, N, V, P, -(u_view_rot * P).z);
    for (int i = 0; i < u_light_count; ++i) {
        color += shade_punctual(lights[i], s, P, N, V);
    }
    out_color = vec4(finite_clamp(color, u_hdr_clamp), 1.0);
}
