// Low-discrepancy points on the unit square, for sampling that must converge as samples add up.

// The i-th of n Hammersley points: ((i + 0.5) / n, the bits of i mirrored).
vec2 hammersley(uint i, uint n) {
    uint bits = (i << 16u) | (i >> 16u);
    bits = ((bits & 0x55555555u) << 1u) | ((bits & 0xAAAAAAAAu) >> 1u);
    bits = ((bits & 0x33333333u) << 2u) | ((bits & 0xCCCCCCCCu) >> 2u);
    bits = ((bits & 0x0F0F0F0Fu) << 4u) | ((bits & 0xF0F0F0F0u) >> 4u);
    bits = ((bits & 0x00FF00FFu) << 8u) | ((bits & 0xFF00FF00u) >> 8u);
    return vec2((float(i) + 0.5) / float(n), float(bits) * 2.3283064365386963e-10);
}

// The i-th point of the R2 sequence (Roberts 2018): additive, so that its first k points are
// evenly spread for every k, as samples added frame after frame need.
vec2 r2_point(uint i) {
    return fract(vec2(0.5) + float(i) * vec2(0.7548776662466927, 0.5698402909980532));
}

// A per-pixel offset in [0, 1)^2 (integer hash of the pixel): a Cranley-Patterson rotation that
// decorrelates neighbouring pixels' point sets while each stays stratified.
vec2 pixel_rotation(ivec2 px) {
    uvec2 v = uvec2(px) * uvec2(1597334673u, 3812015801u);
    uint n = (v.x ^ v.y) * 1597334673u;
    uvec2 r = uvec2(n, n * 3812015801u);
    return vec2(r >> 8u) * (1.0 / 16777216.0);
}
