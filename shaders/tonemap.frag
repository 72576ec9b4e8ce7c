#version 430 core
// HDR -> display: exposure, tone mapping, sRGB encoding. Runs last on the lit image.

#include "common/color.glsl"

uniform sampler2D u_hdr;
uniform float u_exposure;
uniform int u_tonemap;  // 0 aces, 1 reinhard, 2 none

out vec4 out_color;

void main() {
    vec3 hdr = texelFetch(u_hdr, ivec2(gl_FragCoord.xy), 0).rgb;
    out_color = vec4(srgb_encode(tonemap(finite_clamp(hdr, 65504.0) * u_exposure, u_tonemap)), 1.0);
}
