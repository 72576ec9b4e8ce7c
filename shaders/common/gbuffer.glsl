// G-buffer encoding and decoding. The layout itself is generated from viewer/render/gbuffer.py.

#include "common/octahedral.glsl"

// Unit vector -> [0,1]^2 (octahedral mapping, Cigolle et al. 2014).
vec2 encode_normal(vec3 n) {
    return oct_encode(n);
}

vec3 decode_normal(vec2 e) {
    return oct_decode(e);
}

