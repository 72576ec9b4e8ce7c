#version 430 core
// Skins and morph targets, once per frame per deformed instance (viewer/render/gpu/deform_buffers.py):
// each mesh vertex, not each index the rasteriser fetches, is moved once, on every core, and the
// geometry passes then draw the result like any mesh. Morph targets first (glTF 2.0, 3.7.2.2:
// base plus weighted deltas), then linear blend skinning (3.7.3: the weighted sum of the joints'
// world(joint) * inverse bind matrices), or the instance's model matrix for a mesh without a skin.
// Everything comes out in camera-relative world space; the palettes were made so in float64.
// With MOTION_VECTORS the previous frame's position is made too, from the previous weights and
// palette.

layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Rest { vec4 rest[]; };  // the mesh VBO, 3 vec4 per vertex: p n.x | n.yz uv | t
layout(std430, binding = 1) readonly buffer Influences { vec4 influences[]; };  // per set: joints, weights
layout(std430, binding = 2) readonly buffer Palette { vec4 joint_rows[]; };  // 3 rows per joint: now, then before
layout(std430, binding = 3) readonly buffer MorphDeltas { vec4 morph_deltas[]; };  // [target][vertex][p, n, t]
layout(std430, binding = 4) readonly buffer MorphWeights { float morph_weights[]; };  // now, then before
layout(std430, binding = 5) writeonly buffer Deformed { vec4 deformed[]; };  // position, normal, tangent, previous position

uniform int u_vertices;
uniform int u_skin_sets;      // 0: no skin (the model matrices place it), 1 or 2 sets of four joints
uniform int u_joint_count;    // where the previous palette starts
uniform int u_morph_targets;
uniform mat4 u_model;         // mesh -> camera-relative world, for a mesh without a skin
uniform mat4 u_prev_model;

// The three rows of an affine matrix.
struct Rows { vec4 r0, r1, r2; };

void add_joint(inout Rows m, int joint, float w) {
    m.r0 += w * joint_rows[3 * joint];
    m.r1 += w * joint_rows[3 * joint + 1];
    m.r2 += w * joint_rows[3 * joint + 2];
}

Rows skin_rows(int vertex, int palette) {
    Rows m = Rows(vec4(0.0), vec4(0.0), vec4(0.0));
    for (int s = 0; s < u_skin_sets; ++s) {  // no dynamic component indexing: it is slow on llvmpipe
        ivec4 j = ivec4(influences[(vertex * u_skin_sets + s) * 2]) + palette;
        vec4 w = influences[(vertex * u_skin_sets + s) * 2 + 1];
        add_joint(m, j.x, w.x);
        add_joint(m, j.y, w.y);
        add_joint(m, j.z, w.z);
        add_joint(m, j.w, w.w);
    }
    return m;
}

Rows model_rows(mat4 m) {
    mat4 t = transpose(m);
    return Rows(t[0], t[1], t[2]);
}

vec3 apply(Rows m, vec3 p) {
    vec4 h = vec4(p, 1.0);
    return vec3(dot(m.r0, h), dot(m.r1, h), dot(m.r2, h));
}

// inverse(transpose(A)) up to a positive scale, A the 3x3 part: the cofactors, signed by det(A).
mat3 normal_matrix(Rows m) {
    mat3 a = transpose(mat3(m.r0.xyz, m.r1.xyz, m.r2.xyz));
    mat3 c = mat3(cross(a[1], a[2]), cross(a[2], a[0]), cross(a[0], a[1]));
    return dot(a[0], c[0]) < 0.0 ? -c : c;
}

// v / |v|, and 0 (not NaN) for a zero vector.
vec3 unit_or_zero(vec3 v) {
    return v * inversesqrt(max(dot(v, v), 1e-30));
}

void main() {
    int v = int(gl_GlobalInvocationID.x);
    if (v >= u_vertices) return;
    vec4 a = rest[3 * v], b = rest[3 * v + 1], t = rest[3 * v + 2];
    vec3 p = a.xyz, n = vec3(a.w, b.xy);
    vec3 p_prev = p;
    for (int k = 0; k < u_morph_targets; ++k) {
        int d = (k * u_vertices + v) * 3;
        float w = morph_weights[k];
        p += w * morph_deltas[d].xyz;
        n += w * morph_deltas[d + 1].xyz;
        t.xyz += w * morph_deltas[d + 2].xyz;
#ifdef MOTION_VECTORS
        p_prev += morph_weights[u_morph_targets + k] * morph_deltas[d].xyz;
#endif
    }
    Rows m = u_skin_sets > 0 ? skin_rows(v, 0) : model_rows(u_model);
    vec4 position = vec4(apply(m, p), 1.0);
    int out_at = v * 4;
    deformed[out_at] = position;
    // Unit length before the rasteriser interpolates them: a blended joint matrix that shrinks
    // (linear blend skinning at a bend) would otherwise give its vertex less pull on the pixel.
    deformed[out_at + 1] = vec4(unit_or_zero(normal_matrix(m) * n), 0.0);
    deformed[out_at + 2] = vec4(unit_or_zero(vec3(dot(m.r0.xyz, t.xyz), dot(m.r1.xyz, t.xyz), dot(m.r2.xyz, t.xyz))), t.w);
#ifdef MOTION_VECTORS
    Rows before = u_skin_sets > 0 ? skin_rows(v, u_joint_count) : model_rows(u_prev_model);
    deformed[out_at + 3] = vec4(apply(before, p_prev), 1.0);
#endif  // else the previous position is not read (mesh.vert reads it for MOTION_VECTORS only)
}
