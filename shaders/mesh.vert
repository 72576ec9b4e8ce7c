#version 430 core
// Geometry for the G-buffer, forward and transparent passes, in camera-relative world space.
// A mesh's program compiles in only the vertex data it has (viewer/render/gpu_scene.py):
// a second UV set, vertex colours, morph targets, a skin. Attribute locations are left to the
// linker so that any combination fits in the 16 that every GPU has.

in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
in vec4 in_tangent;
#ifdef HAS_UV1
in vec2 in_uv1;
#endif
#ifdef HAS_COLOR
in vec4 in_color;
#endif

#ifdef SKINNED
#include "common/skinning.glsl"
#else
// Per instance (instanced draws): mesh -> camera-relative world, now and one frame ago.
in mat4 in_model;
in mat4 in_prev_model;
#endif
#ifdef MORPHED
#include "common/morph.glsl"
#endif

uniform mat4 u_view_proj;       // camera-relative world -> clip
uniform mat4 u_prev_view_proj;  // the previous camera, relative to the current camera position

out vec3 v_position;
out vec3 v_normal;
out vec2 v_uv;
out vec2 v_uv1;
out vec4 v_color;
out vec4 v_tangent;
out vec4 v_clip;
out vec4 v_prev_clip;

// The normal matrix, inverse(transpose(m)) up to a positive scale (normals are renormalised):
// the cofactor matrix, times the sign of the determinant so that a mirroring keeps them outward.
mat3 normal_matrix(mat3 m) {
    mat3 c = mat3(cross(m[1], m[2]), cross(m[2], m[0]), cross(m[0], m[1]));
    return dot(m[0], c[0]) < 0.0 ? -c : c;
}

void main() {
    vec3 p = in_position, n = in_normal, t = in_tangent.xyz;
    vec3 p_prev = in_position;
#ifdef MORPHED
    morph(gl_VertexID, 0, p, n, t);
    p_prev = morph_position(gl_VertexID, u_morph_targets, in_position);
#endif
#ifdef SKINNED
    mat4 model = skin_matrix(0);
    mat4 prev_model = skin_matrix(u_joint_count);
#else
    mat4 model = in_model;
    mat4 prev_model = in_prev_model;
#endif
    vec4 world = model * vec4(p, 1.0);
    v_position = world.xyz;
    v_normal = normal_matrix(mat3(model)) * n;
    v_tangent = vec4(mat3(model) * t, in_tangent.w);
    v_uv = in_uv;
#ifdef HAS_UV1
    v_uv1 = in_uv1;
#else
    v_uv1 = in_uv;
#endif
#ifdef HAS_COLOR
    v_color = in_color;
#else
    v_color = vec4(1.0);
#endif
    gl_Position = u_view_proj * world;
    v_clip = gl_Position;
    v_prev_clip = u_prev_view_proj * (prev_model * vec4(p_prev, 1.0));
}
