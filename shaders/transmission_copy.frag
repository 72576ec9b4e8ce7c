#version 430 core
// The lit opaque frame into the transmission source's base level (viewer/render/passes/
// transmission.py), clamped to fp16's largest finite value: the HDR target is float32 and may
// hold more, and an Inf would spread to every mip level above it.

#include "common/color.glsl"

uniform sampler2D u_source;

out vec4 out_color;

void main() {
    out_color = vec4(finite_clamp(texelFetch(u_source, ivec2(gl_FragCoord.xy), 0).rgb, 65504.0), 1.0);
}
