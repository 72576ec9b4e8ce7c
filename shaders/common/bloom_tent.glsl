// The bloom chain's upsample: a 3x3 tent (1 2 1 x 1 2 1 / 16) of bilinear taps one texel of
// `source` apart, at `uv`. Taps outside the image add nothing, so the chain never creates energy.
// Shared by the chain's own upsamples (shaders/bloom.frag) and by its last one, which the tone map
// does as it reads the image (shaders/tonemap.frag).
//
// The nine taps weigh four texels per axis; each adjacent pair of those is one bilinear tap at
// the pair's weighted centre, so the same filter takes 2 x 2 fetches instead of 9 (on llvmpipe a
// bilinear fetch is most of the cost). Per axis, with x the position in texel centres, f its
// fraction, and m the inside-the-image test of the taps at -1, 0, +1 texels, the texels
// i0 - 1 .. i0 + 2 weigh m-(1-f), m-f + 2m0(1-f), 2m0 f + m+(1-f), m+ f (quarters).

bool bloom_inside(vec2 uv) {
    return all(greaterThanEqual(uv, vec2(0.0))) && all(lessThanEqual(uv, vec2(1.0)));
}

// Per axis: x and y hold the two pairs' sample positions (texel units, centres at +0.5), z and w
// their weights.
vec4 bloom_pairs(float x, float lo, float mid, float hi) {
    float i0 = floor(x);
    float f = x - i0;
    float w0 = lo * (1.0 - f), w1 = lo * f + 2.0 * mid * (1.0 - f);
    float w2 = 2.0 * mid * f + hi * (1.0 - f), w3 = hi * f;
    float wa = w0 + w1, wb = w2 + w3;
    return vec4(i0 - 0.5 + w1 / max(wa, 1e-30), i0 + 1.5 + w3 / max(wb, 1e-30), wa * 0.25, wb * 0.25);
}

vec3 bloom_tent(sampler2D source, vec2 uv, vec2 t) {
    vec2 size = vec2(textureSize(source, 0));
    vec2 x = uv * size - 0.5;  // texel-centre coordinates
    // Whether each of the nine taps is inside: separable, as the taps lie on a grid.
    vec3 mx = vec3(bloom_inside(vec2(uv.x - t.x, 0.5)), bloom_inside(vec2(uv.x, 0.5)), bloom_inside(vec2(uv.x + t.x, 0.5)));
    vec3 my = vec3(bloom_inside(vec2(0.5, uv.y - t.y)), bloom_inside(vec2(0.5, uv.y)), bloom_inside(vec2(0.5, uv.y + t.y)));
    vec4 px = bloom_pairs(x.x, mx.x, mx.y, mx.z), py = bloom_pairs(x.y, my.x, my.y, my.z);
    return (texture(source, vec2(px.x, py.x) / size).rgb * (px.z * py.z)
          + texture(source, vec2(px.y, py.x) / size).rgb * (px.w * py.z)
          + texture(source, vec2(px.x, py.y) / size).rgb * (px.z * py.w)
          + texture(source, vec2(px.y, py.y) / size).rgb * (px.w * py.w));
}
