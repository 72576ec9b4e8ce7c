#version 430 core
// Geometry for the G-buffer, forward and transparent passes, in camera-relative world space.
// A mesh's program compiles in only the vertex data it has (viewer/render/gpu/gpu_scene.py): a
// second UV set, vertex colours. A skinned or morphed mesh (DEFORMED) arrives already moved
// into camera-relative world space by shaders/deform.comp, with last frame's position beside.
// Attribute locations are left to the linker, so any combination fits in the 16 every GPU has.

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
#ifdef DEFORMED
in vec3 in_prev_position;
#else
// Per instance (instanced draws): mesh -> camera-relative world, now and one frame ago.
in mat4 in_model;
in mat4 in_prev_model;
#endif

uniform mat4 u_view_proj;       // camera-relative world -> clip
uniform mat4 u_prev_view_proj;  // the previous camera, relative to the current camera position

out vec3 v_position;
out vec3 v_normal;
out vec2 v_uv;
out vec2 v_uv1;
#ifdef HAS_COLOR
out vec4 v_color;  // without colours the fragment shaders use white: no interpolant to pay for
#endif
out vec4 v_tangent;
#ifdef VOLUME
out vec3 v_model_scale;  // a volume's thickness is in the mesh's units (common/transmission.glsl)
#endif
out vec4 v_prev_clip;  // velocity: where the vertex was; where it is now is gl_FragCoord

// The normal matrix, inverse(transpose(m)) up to a positive scale (normals are renormalised):
// the cofactor matrix, times the sign of the determinant so that a mirroring keeps them outward.
mat3 normal_matrix(mat3 m) {
    mat3 c = mat3(cross(m[1], m[2]), cross(m[2], m[0]), cross(m[0], m[1]));
    return dot(m[0], c[0]) < 0.0 ? -c : c;
}

// v / |v|, and 0 (not NaN) for a zero vector.
vec3 unit_or_zero(vec3 v) {
    return v * inversesqrt(max(dot(v, v), 1e-30));
}

void main() {
#ifdef DEFORMED
    vec4 world = vec4(in_position, 1.0);
    v_normal = in_normal;
    v_tangent = in_tangent;
#ifdef VOLUME
    v_model_scale = vec3(1.0);  // (deformed vertices arrive in world units; a skin's scale is in its joints)
#endif
#else
    vec4 world = in_model * vec4(in_position, 1.0);
    // Unit length per vertex, as the float64 references have them: under a non-uniform scale the
    // normal matrix stretches each vertex's normal by another amount, which would bias the blend.
    v_normal = unit_or_zero(normal_matrix(mat3(in_model)) * in_normal);
    v_tangent = vec4(unit_or_zero(mat3(in_model) * in_tangent.xyz), in_tangent.w);
#ifdef VOLUME
    v_model_scale = vec3(length(in_model[0].xyz), length(in_model[1].xyz), length(in_model[2].xyz));
#endif
#endif
    v_position = world.xyz;
    v_uv = in_uv;
#ifdef HAS_UV1
    v_uv1 = in_uv1;
#else
    v_uv1 = in_uv;
#endif
#ifdef HAS_COLOR
    v_color = in_color;
#endif
    gl_Position = u_view_proj * world;
#if defined(MOTION_VECTORS) && defined(DEFORMED)  // the G-buffer's velocity target: where it was one frame ago
    v_prev_clip = u_prev_view_proj * vec4(in_prev_position, 1.0);
#elif defined(MOTION_VECTORS)
    v_prev_clip = u_prev_view_proj * (in_prev_model * vec4(in_position, 1.0));
#else
    v_prev_clip = gl_Position;
#endif
}
