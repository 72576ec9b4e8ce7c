#version 430 core
// Geometry for the G-buffer and forward passes, in camera-relative world space.

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_tangent;
// Per instance (instanced draws, viewer/render/gpu_scene.py):
layout(location = 4) in mat4 in_model;          // mesh -> camera-relative world
layout(location = 8) in mat3 in_normal_matrix;  // inverse transpose of in_model's 3x3
layout(location = 11) in mat4 in_prev_model;    // the previous frame's in_model (velocity)

uniform mat4 u_view_proj;      // camera-relative world -> clip
uniform mat4 u_prev_view_proj;  // the previous camera, relative to the current camera position

out vec3 v_position;
out vec3 v_normal;
out vec2 v_uv;
out vec4 v_tangent;
out vec4 v_clip;
out vec4 v_prev_clip;

void main() {
    vec4 world = in_model * vec4(in_position, 1.0);
    v_position = world.xyz;
    v_normal = in_normal_matrix * in_normal;
    v_tangent = vec4(mat3(in_model) * in_tangent.xyz, in_tangent.w);
    v_uv = in_uv;
    gl_Position = u_view_proj * world;
    v_clip = gl_Position;
    v_prev_clip = u_prev_view_proj * (in_prev_model * vec4(in_position, 1.0));
}
