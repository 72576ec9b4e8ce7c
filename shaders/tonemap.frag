#version 430 core
// HDR -> display: the bloom composite, exposure, tone mapping, sRGB encoding. Runs last on the lit image.

#include "common/color.glsl"

uniform sampler2D u_hdr;
uniform float u_exposure;
#ifdef BLOOM
// The glow: the bloom chain's top level, brought to the image by its last upsample here, scaled
// by bloom.intensity / (levels * exposure) (viewer/render/passes/bloom.py).
#include "common/bloom_tent.glsl"
uniform sampler2D u_bloom;  // linear filtering
uniform vec2 u_bloom_texel;
uniform float u_bloom_scale;
#endif
// TONEMAP: the operator, 0 aces, 1 reinhard, 2 none, 3 neutral: compiled in, so that the frame
// pays for one curve (as a uniform, llvmpipe evaluated every curve at every pixel)

layout(location = 0) out vec4 out_color;
#ifdef DISPLAY_COPY
layout(location = 1) out vec4 out_display;  // the same, sRGB-encoded: temporal AA's picture where it keeps the sample
#endif

void main() {
    vec3 hdr = texelFetch(u_hdr, ivec2(gl_FragCoord.xy), 0).rgb;
#ifdef BLOOM
    vec2 uv = gl_FragCoord.xy / vec2(textureSize(u_hdr, 0));
    hdr += finite_clamp(bloom_tent(u_bloom, uv, u_bloom_texel) * u_bloom_scale, 65504.0);
#endif
    // The HDR target is float32 and may hold sums of many clamped lights; 1e18 keeps the tone
    // curve's v * v inside float range, far beyond where every curve is white.
    vec3 shown = tonemap(finite_clamp(finite_clamp(hdr, 3.0e38) * u_exposure, 1.0e18), TONEMAP);
#ifdef LINEAR_OUTPUT
    // Display values, linear: temporal AA encodes them. Alpha: their perceptual luma (the square
    // root of YCoCg's Y), where temporal AA looks for what its resolve can change.
    vec3 linear_shown = clamp(shown, 0.0, 1.0);
    out_color = vec4(linear_shown, sqrt(dot(linear_shown, vec3(0.25, 0.5, 0.25))));
#ifdef DISPLAY_COPY
    out_display = vec4(srgb_encode(linear_shown), 1.0);
#endif
#else
    out_color = vec4(srgb_encode(shown), 1.0);
#endif
}
