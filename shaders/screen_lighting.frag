#version 430 core
// The screen-filling lighting pass: ambient, directional lights and emission for every
// covered pixel, the background colour elsewhere. Point and spot lights are added on top by
// the light-volume pass. The terms AMBIENT, DIRECTIONAL and EMISSION are compiled in only
// where the frame plan keeps them (viewer/render/passes/screen_lighting.py).

#include "common/color.glsl"
#include "common/brdf.glsl"
#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "common/lights.glsl"
#include "common/environment.glsl"
#include "common/gbuffer_read.glsl"

uniform vec3 u_background;

out vec4 out_color;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float vdepth = texelFetch(gb_vdepth_tex, px, 0).r;
    if (vdepth <= 0.0) {
        out_color = vec4(finite_clamp(u_background, u_hdr_clamp), 1.0);
        return;
    }
    Surface s = gbuffer_surface(px);
    vec3 P = reconstruct_position(gl_FragCoord.xy, vdepth);
    vec3 V = view_direction(P);
    surface_view(s, V);
    vec3 N = s.normal;
    float ao = ambient_occlusion(gl_FragCoord.xy, u_viewport);
    vec3 color = vec3(0.0);
#if defined(EMISSION) || defined(MAT_UNLIT)
    color += surface_emission(s, V);  // under a clearcoat; an unlit surface's base colour
#endif
#ifdef AMBIENT
    color += environment_light(s, N, V, ao);
#endif
#ifdef DIRECTIONAL
#ifdef AO_DIRECT  // look-dev (ssao.direct): AO scales direct light too
    color += shade_directional(s, N, V, P, vdepth) * ao;
#else
    color += shade_directional(s, N, V, P, vdepth);
#endif
#endif
    out_color = vec4(finite_clamp(color, u_hdr_clamp), 1.0);
}
