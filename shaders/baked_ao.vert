#version 430 core
// Baked AO (viewer/render/passes/baked_ao.py): a still mesh again, with its lightmap coordinates.
// Mesh-local positions, one instance per draw, camera-relative as everywhere else.

in vec3 in_position;
in vec2 in_lightmap_uv;

uniform mat4 u_model;      // mesh -> camera-relative world
uniform mat4 u_view_proj;  // camera-relative world -> clip, as the G-buffer rasterised it
uniform vec3 u_cam_forward;  // the view direction: linear view depth = dot(p, forward)

out vec2 v_lightmap_uv;
out float v_view_depth;

void main() {
    vec4 world = u_model * vec4(in_position, 1.0);
    v_lightmap_uv = in_lightmap_uv;
    v_view_depth = dot(world.xyz, u_cam_forward);
    gl_Position = u_view_proj * world;
}
