#version 430 core
// The geometry pass: one draw per mesh writes every G-buffer target at once (MRT).

#include "common/color.glsl"
#include "common/brdf.glsl"
#include "common/gbuffer.glsl"
#include "common/gbuffer_features.glsl"
#include "common/material.glsl"
#include "gbuffer_outputs"

uniform vec3 u_cam_forward;  // world-space view direction
uniform vec2 u_viewport;
uniform vec2 u_jitter;       // this frame's sub-pixel offset of the image, pixels (TAA): no motion

in vec4 v_prev_clip;

void main() {
    Surface s = sample_material();
    if (alpha_discarded(s.alpha)) discard;
    gb_albedo = vec4(srgb_encode(s.base_color), s.occlusion);
    gb_normal = encode_normal(s.normal);
    gb_material = vec2(s.metallic, s.roughness);
    gb_emissive = vec4(finite_clamp(s.emissive, 65504.0), s.lit);  // alpha: 0 for an unlit surface
#ifdef GB_HAS_SPECULAR
#ifdef MAT_DIFFUSE_TRANSMISSION
    gb_specular = pack_translucency(encode_specular(s), s);
#else
    gb_specular = encode_specular(s);
#endif
#endif
#ifdef GB_HAS_LAYERS
    gb_layers = encode_layers(s);
#endif
    // Linear view depth, strictly positive for geometry (0 marks the background).
    gb_vdepth = max(dot(v_position, u_cam_forward), 1e-30);
#ifdef GB_HAS_VELOCITY
    // Where this point was on screen in the previous frame, as a pixel offset to now. Now is the
    // pixel centre, gl_FragCoord: the same point as an interpolated clip position, one varying less.
    // Both ends are unjittered (the previous clip matrix is), so that a jitter is no motion.
    vec2 now = (gl_FragCoord.xy - u_jitter) / u_viewport * 2.0 - 1.0;
    vec2 before = v_prev_clip.w > 1e-30 ? v_prev_clip.xy / v_prev_clip.w : now;
    vec2 velocity = (now - before) * 0.5 * u_viewport;
    gb_velocity = all(lessThan(abs(velocity), vec2(65504.0))) ? velocity : vec2(0.0);
#endif
#ifdef GB_HAS_POSITION
    gb_position = vec4(v_position, 1.0);
#endif
}
