#version 430 core
// The AO passes' mask at the AO resolution, as depth: 1 where the frame pixel an AO texel stands
// for (common/ao.glsl frame_pixel) has geometry, 0 on the sky. The AO passes draw depth-tested
// against it and skip the sky, which on software GL a branch would not (passes/ssao.py).

#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "gbuffer_samplers"
#include "common/ao.glsl"

out vec4 out_color;

void main() {
    gl_FragDepth = texelFetch(gb_vdepth_tex, frame_pixel(), 0).r > 0.0 ? 1.0 : 0.0;
    out_color = vec4(0.0);
}
