#version 430 core
// Still-frame refinement: the finished image of each jittered frame, in linear light, is added to
// a running sum (ADD, blended); the RESOLVE step shows the sum divided by the frame count,
// sRGB-encoded again: the mean of sub-pixel-shifted images, as a box-filtered supersampled image
// is the mean of its sub-pixel samples (viewer/render/passes/accumulate.py).

#include "common/color.glsl"

uniform sampler2D u_source;  // ADD: the finished, sRGB-encoded image; RESOLVE: the linear sum
uniform float u_weight;      // RESOLVE: 1 / the number of frames in the sum

out vec4 out_color;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
#ifdef ADD
    out_color = vec4(srgb_decode(texelFetch(u_source, px, 0).rgb), 1.0);
#else
    out_color = vec4(srgb_encode(texelFetch(u_source, px, 0).rgb * u_weight), 1.0);
#endif
}
