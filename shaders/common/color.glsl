// Colour transfer functions, tone mapping and a heat-map palette.

vec3 srgb_encode(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}

vec3 srgb_decode(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(vec3(0.04045), c));
}

// ACES filmic curve as fitted by Stephen Hill (BakingLab), input in linear sRGB primaries.
vec3 aces_rrt_odt_fit(vec3 v) {
    vec3 a = v * (v + 0.0245786) - 0.000090537;
    vec3 b = v * (0.983729 * v + 0.4329510) + 0.238081;
    return a / b;
}

vec3 tonemap_aces(vec3 c) {
    const mat3 to_aces = mat3(0.59719, 0.07600, 0.02840, 0.35458, 0.90834, 0.13383, 0.04823, 0.01566, 0.83777);
    const mat3 from_aces = mat3(1.60475, -0.10208, -0.00327, -0.53108, 1.10813, -0.07276, -0.07367, -0.00605, 1.07602);
    return clamp(from_aces * aces_rrt_odt_fit(to_aces * c), 0.0, 1.0);
}

vec3 tonemap_reinhard(vec3 c) {
    return c / (1.0 + c);
}

// Khronos PBR Neutral (2024): colours below 0.76 pass unchanged but for a small offset near
// black, so that a base colour shows as itself under white light of 1; above, a smooth rolloff
// to white. The Khronos Sample Viewer's default, so the comparisons with it use it.
vec3 tonemap_neutral(vec3 c) {
    const float start = 0.8 - 0.04;
    const float desaturation = 0.15;
    float x = min(c.r, min(c.g, c.b));
    float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    c -= offset;
    float peak = max(c.r, max(c.g, c.b));
    if (peak < start) return c;
    const float d = 1.0 - start;
    float new_peak = 1.0 - d * d / (peak + d - start);
    c *= new_peak / peak;
    float g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0);
    return clamp(mix(c, vec3(new_peak), g), 0.0, 1.0);
}

// 0 = aces, 1 = reinhard, 2 = none (clamp), 3 = neutral
vec3 tonemap(vec3 c, int op) {
    c = max(c, vec3(0.0));
    if (op == 0) return tonemap_aces(c);
    if (op == 1) return tonemap_reinhard(c);
    if (op == 3) return tonemap_neutral(c);
    return clamp(c, 0.0, 1.0);
}

// Turbo colour map, polynomial fit by Anton Mikhailov (Google, 2019): t in [0, 1], dark blue
// through green and yellow to dark red.
vec3 heat(float t) {
    const vec4 r4 = vec4(0.13572138, 4.61539260, -42.66032258, 132.13108234);
    const vec4 g4 = vec4(0.09140261, 2.19418839, 4.84296658, -14.18503333);
    const vec4 b4 = vec4(0.10667330, 12.64194608, -60.58204836, 110.36276771);
    const vec2 r2 = vec2(-152.94239396, 59.28637943);
    const vec2 g2 = vec2(4.27729857, 2.82956604);
    const vec2 b2 = vec2(-89.90310912, 27.34824973);
    t = clamp(t, 0.0, 1.0);
    vec4 v4 = vec4(1.0, t, t * t, t * t * t);
    vec2 v2 = v4.zw * v4.z;
    return clamp(vec3(dot(v4, r4) + dot(v2, r2), dot(v4, g4) + dot(v2, g2), dot(v4, b4) + dot(v2, b2)), 0.0, 1.0);
}

// Clamp to [0, hi] with NaN replaced by zero, so that no pass stores a non-finite value. +Inf
// (a sum that overflowed) becomes hi: a blown-out pixel stays white rather than turning black.
vec3 finite_clamp(vec3 c, float hi) {
    bvec3 nan = bvec3(isnan(c.x), isnan(c.y), isnan(c.z));
    return clamp(mix(c, vec3(0.0), nan), 0.0, hi);
}
