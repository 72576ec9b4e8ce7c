#version 430 core
// Bloom after Jimenez, "Next Generation Post Processing in Call of Duty: Advanced Warfare"
// (SIGGRAPH 2014): a bright pass with a soft knee, a chain of 13-tap downsamples (the first
// weighted by the Karis average, 1 / (1 + luma), so that a single bright pixel cannot flicker
// the whole glow), and a chain of 3x3 tent upsamples that add each level back. Taps outside
// the image add nothing, so the chain never creates energy; every value is kept finite and
// within the fp16 range.
//
// One file, three steps: PREFILTER (bright pass + first downsample), DOWNSAMPLE, UPSAMPLE (the
// tent of common/bloom_tent.glsl; the last one, onto the image, is the tone map's).

#include "common/color.glsl"
#include "common/bloom_tent.glsl"

uniform sampler2D u_source;   // linear filtering
uniform vec2 u_texel;         // 1 / source size
uniform vec2 u_target_size;   // pixels of the target being written
out vec4 out_color;

float luma(vec3 c) {
    return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

#ifdef PREFILTER
uniform sampler2D u_emissive;  // emission always glows, whatever the threshold
uniform float u_exposure;
uniform float u_threshold;
uniform float u_knee;

// Soft-knee threshold on the brightest channel (quadratic between threshold - knee and + knee).
vec3 bright(vec2 uv) {
    vec3 e = finite_clamp(texture(u_emissive, uv).rgb, 65504.0) * u_exposure;
    vec3 c = max(finite_clamp(texture(u_source, uv).rgb, 65504.0) * u_exposure - e, vec3(0.0));
    float b = max(c.r, max(c.g, c.b));
    float soft = clamp(b - u_threshold + u_knee, 0.0, 2.0 * u_knee);
    soft = soft * soft / (4.0 * u_knee + 1e-5);
    return c * (max(soft, b - u_threshold) / max(b, 1e-5)) + e;
}
#define FETCH(uv) bright(uv)
#else
#define FETCH(uv) texture(u_source, uv).rgb
#endif

vec3 tap(vec2 uv) {
    bool inside = all(greaterThanEqual(uv, vec2(0.0))) && all(lessThanEqual(uv, vec2(1.0)));
    return inside ? FETCH(uv) : vec3(0.0);
}

#if defined(PREFILTER) || defined(DOWNSAMPLE)
// 13 taps in five overlapping 2x2 boxes: centre box 0.5, four corner boxes 0.125 each.
vec3 downsample(vec2 uv) {
    vec2 t = u_texel;
    vec3 a = tap(uv + t * vec2(-2, 2)), b = tap(uv + t * vec2(0, 2)), c = tap(uv + t * vec2(2, 2));
    vec3 d = tap(uv + t * vec2(-2, 0)), e = tap(uv), f = tap(uv + t * vec2(2, 0));
    vec3 g = tap(uv + t * vec2(-2, -2)), h = tap(uv + t * vec2(0, -2)), i = tap(uv + t * vec2(2, -2));
    vec3 j = tap(uv + t * vec2(-1, 1)), k = tap(uv + t * vec2(1, 1));
    vec3 l = tap(uv + t * vec2(-1, -1)), m = tap(uv + t * vec2(1, -1));
    vec3 boxes[5] = vec3[5]((j + k + l + m) * 0.25, (a + b + d + e) * 0.25, (b + c + e + f) * 0.25,
                            (d + e + g + h) * 0.25, (e + f + h + i) * 0.25);
    float weights[5] = float[5](0.5, 0.125, 0.125, 0.125, 0.125);
    vec3 sum = vec3(0.0);
#ifdef PREFILTER
    float total = 0.0;
    for (int n = 0; n < 5; ++n) {
        float w = weights[n] / (1.0 + luma(boxes[n]));  // Karis average
        sum += boxes[n] * w;
        total += w;
    }
    return sum / max(total, 1e-30);
#else
    for (int n = 0; n < 5; ++n) sum += boxes[n] * weights[n];
    return sum;
#endif
}
#endif

void main() {
    vec2 uv = gl_FragCoord.xy / u_target_size;
#if defined(PREFILTER) || defined(DOWNSAMPLE)
    vec3 c = downsample(uv);
#else
    vec3 c = bloom_tent(u_source, uv, u_texel);
#endif
#if defined(PREFILTER) || defined(DOWNSAMPLE)
    out_color = vec4(finite_clamp(c, 65504.0), 1.0);
#else
    out_color = vec4(finite_clamp(c, 65504.0), 0.0);  // added by blending: leave alpha alone
#endif
}
