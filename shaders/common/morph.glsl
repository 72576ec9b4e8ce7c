// Morph targets (glTF 2.0, 3.7.2.2): base attributes plus the weighted sum of each target's
// deltas. Deltas are read by vertex index from a buffer laid out [target][vertex][position,
// normal, tangent]; weights hold this frame's, then the previous frame's (for velocity).

layout(std430, binding = 6) readonly buffer MorphDeltas { vec4 morph_deltas[]; };
layout(std430, binding = 7) readonly buffer MorphWeights { float morph_weights[]; };
uniform int u_morph_targets;
uniform int u_morph_vertices;

void morph(int vertex, int weights_at, inout vec3 p, inout vec3 n, inout vec3 t) {
    for (int k = 0; k < u_morph_targets; ++k) {
        float w = morph_weights[weights_at + k];
        int at = (k * u_morph_vertices + vertex) * 3;
        p += w * morph_deltas[at].xyz;
        n += w * morph_deltas[at + 1].xyz;
        t += w * morph_deltas[at + 2].xyz;
    }
}

vec3 morph_position(int vertex, int weights_at, vec3 p) {
    for (int k = 0; k < u_morph_targets; ++k) {
        p += morph_weights[weights_at + k] * morph_deltas[(k * u_morph_vertices + vertex) * 3].xyz;
    }
    return p;
}
