#version 430 core
// Shade one covered pixel from the G-buffer with one light; volumes blend additively.
// Built with COUNT_ONLY it writes 1 per touched pixel instead (the `lights` debug view).
// The pass draws back faces with the depth test inverted (GEQUAL) and depth clamping on,
// which stays correct when the camera is inside a volume or a volume crosses near or far.

#include "common/color.glsl"
#include "common/brdf.glsl"
#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "common/lights.glsl"
#include "common/gbuffer_read.glsl"

flat in vec4 f_pos_range;
flat in vec4 f_color_type;
flat in vec4 f_dir_scale;
flat in vec4 f_spot_offset;

out vec4 out_color;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float vdepth = texelFetch(gb_vdepth_tex, px, 0).r;
    if (vdepth <= 0.0) discard;  // background: nothing to light
#ifdef COUNT_ONLY
    out_color = vec4(1.0, 0.0, 0.0, 0.0);
#else
    PunctualLight light = PunctualLight(f_pos_range, f_color_type, f_dir_scale, f_spot_offset);
    vec3 P = reconstruct_position(gl_FragCoord.xy, vdepth);
    if (!light_reaches(light, P)) discard;  // covered on screen only: no G-buffer reads
    Surface s = gbuffer_surface(px);
    vec3 V = view_direction(P);
    surface_view(s, V);
#ifdef AO_DIRECT  // look-dev (ssao.direct): AO scales direct light too
    out_color = vec4(shade_punctual(light, s, P, s.normal, V) * ambient_occlusion(gl_FragCoord.xy, u_viewport), 0.0);
#else
    out_color = vec4(shade_punctual(light, s, P, s.normal, V), 0.0);
#endif
#endif
}
