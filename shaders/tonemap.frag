#version 430 core
// HDR -> display: exposure, tone mapping, sRGB encoding. Runs last on the lit image.

#include "common/color.glsl"

uniform sampler2D u_hdr;
uniform float u_exposure;
uniform int u_tonemap;  // 0 aces, 1 reinhard, 2 none

out vec4 out_color;

void main() {
    vec3 hdr = texelFetch(u_hdr, ivec2(gl_FragCoord.xy), 0).rgb;
    // The HDR target is float32 and may hold sums of many clamped lights; 1e18 keeps the tone
    // curve's v * v inside float range, far beyond where every curve is white.
    out_color = vec4(srgb_encode(tonemap(finite_clamp(finite_clamp(hdr, 3.0e38) * u_exposure, 1.0e18), u_tonemap)), 1.0);
}
