#version 430 core
// The G-buffer precision study (viewer/bench/precision.py): one raster pass writes the same
// surface in every candidate encoding at once, so that each can be decoded on the CPU and judged
// against the ray-cast oracle. Not part of the renderer.

#include "common/color.glsl"
#include "common/brdf.glsl"
#include "common/gbuffer.glsl"
#include "common/material.glsl"

uniform vec3 u_cam_forward;
uniform vec3 u_camera_position;  // world, as float32: what a renderer without camera-relative maths has

layout(location = 0) out vec4 pos_rel32;   // RGBA32F camera-relative position
layout(location = 1) out vec4 pos_rel16;   // RGBA16F camera-relative position
layout(location = 2) out vec4 pos_world32; // RGBA32F world position
layout(location = 3) out float vdepth;     // R32F linear view depth
layout(location = 4) out vec4 n32;         // RGBA32F normal
layout(location = 5) out vec4 n16f;       // RGBA16F normal
layout(location = 6) out vec2 n_oct;       // RG16 unorm octahedral normal
layout(location = 7) out vec4 n10;         // RGB10A2 unorm normal * 0.5 + 0.5

void main() {
    Surface s = sample_material();
    pos_rel32 = vec4(v_position, 1.0);
    pos_rel16 = vec4(v_position, 1.0);
    pos_world32 = vec4(v_position + u_camera_position, 1.0);
    vdepth = dot(v_position, u_cam_forward);
    n32 = vec4(s.normal, 0.0);
    n16f = vec4(s.normal, 0.0);
    n_oct = encode_normal(s.normal);
    n10 = vec4(s.normal * 0.5 + 0.5, 1.0);
}
