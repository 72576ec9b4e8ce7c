#version 430 core
// The AA mask: 1 on geometric edges of the G-buffer (common/edge_mask.glsl), 0 elsewhere.

#include "common/gbuffer.glsl"
#include "gbuffer_samplers"
#include "common/edge_mask.glsl"

out float out_edge;

void main() {
    out_edge = is_edge(ivec2(gl_FragCoord.xy)) ? 1.0 : 0.0;
}
