#version 430 core
// Temporal antialiasing with upsampling (viewer/render/passes/taa.py): Karis 2014 (UE4's TAA),
// Salvi 2016 (variance clipping), Jimenez 2016 (filmic SMAA T2x), UE4's TAAU for the upsampling.
//
// It runs at the output size. Each output pixel takes
// - the current frame's sample nearest to it: the render texel whose jittered centre (a texel
//   centre c shows the unjittered point c - jitter) lies nearest; the 2 x 2 texels around the
//   point (moving) or the nearest one's cross (still) give the clip box;
// - the history (linear display colour; RGBA16F at the output size) where the point was a frame
//   ago, along the velocity of the nearest surface around it (so an edge moves with the object in
//   front), read with a 5-tap Catmull-Rom so that resampling blurs it less;
// and rejects the history where it cannot be the same surface: off screen, after a reset, where
// the previous frame's view depths around where the point was do not overlap the depths the
// surfaces around it had then (disocclusion), and where it is not finite. The history left is
// clipped towards the neighbourhood's mean in YCoCg, to the box of mean +- gamma x deviation,
// then blended with the current sample: alpha of the current one, its weight falling off as the
// sample lies further than a pixel's half-diagonal from the output pixel (upsampling: a render
// pixel covers several output pixels). The sums are in linear light, as the box-filtered
// supersampled reference is. It writes the new history and, beside it, the picture: sharpened
// lightly and sRGB-encoded.
//
// Two draws. CLASSIFY, on every pixel: where the current frame's luma varies over the texels the
// resolve reads by less than u_skip_contrast, the clip box is narrower than that, so the resolve
// would lie within about u_skip_contrast of the current sample; there the sample is the picture
// (and the history: written here with WRITE_HISTORY; at render scale 1 the pass copies the frame
// into the history before). It marks the other pixels (depth 1), and the resolve is depth-tested
// to them: software GL skips the shading of the rest.

#include "common/camera.glsl"
#include "common/color.glsl"

#if defined(CLASSIFY) && !defined(WRITE_HISTORY)
// (no colour: the pass copies the frame into the history and its encoded copy into the picture)
#else
layout(location = 0) out vec4 out_history;  // linear colour (alpha unused): the next frame's history
layout(location = 1) out vec4 out_color;    // the picture, sRGB-encoded
#endif

uniform sampler2D u_current;    // the finished image at the render size, jittered: linear display values,
                                // alpha: their perceptual luma (the tone map's, for CLASSIFY)
uniform sampler2D u_vdepth;     // linear view depth at the render size (0: background)
uniform sampler2D u_prev_vdepth;  // the previous frame's, at its render size, from the origin of a texture of the output size
uniform vec2 u_prev_render_size;
uniform vec2 u_prev_jitter;     // the previous frame's jitter, its render pixels
uniform float u_prev_depth_valid;  // 0: u_prev_vdepth holds no previous depth (the depth test is skipped)
#ifdef HAS_VELOCITY
uniform sampler2D u_velocity;   // render pixels since the previous frame, unjittered
#endif
uniform sampler2D u_history;    // the previous resolve: linear colour (output size)
uniform vec2 u_render_size;
uniform vec2 u_output_size;
uniform vec2 u_jitter;          // this frame's jitter, render pixels
uniform float u_alpha;          // the current sample's share where the history holds
uniform float u_motion_alpha;   // its share where the history is resampled half-way between texels
uniform float u_clip_gamma;
uniform float u_history_valid;  // 0 after a reset: the history holds nothing of this view
uniform vec3 u_cam_delta;       // camera position now minus the previous camera's (world axes)
uniform vec3 u_prev_forward;    // the previous camera's view direction
uniform float u_depth_tolerance;  // relative depth difference that still counts as the same surface
uniform float u_sharpen;        // strength of the picture's sharpen
uniform float u_skip_contrast;  // CLASSIFY: the luma range below which the current sample is kept

vec3 rgb_to_ycocg(vec3 c) {
    return vec3(0.25 * c.r + 0.5 * c.g + 0.25 * c.b, 0.5 * c.r - 0.5 * c.b, -0.25 * c.r + 0.5 * c.g - 0.25 * c.b);
}

vec3 ycocg_to_rgb(vec3 c) {
    return vec3(c.x + c.y - c.z, c.x + c.z, c.x - c.y - c.z);
}

// The history at uv: Catmull-Rom through 5 bilinear taps (the corner taps dropped, as their
// weights are small: Jimenez 2016), and from the same taps, for the sharpen, the centre one and
// the mean of the history a pixel away on four sides.
struct HistorySample {
    vec3 color;
    vec3 centre;
    vec3 sides;
};

HistorySample history_sample(vec2 uv) {
    vec2 pos = uv * u_output_size;
    vec2 centre = floor(pos - 0.5) + 0.5;
    vec2 f = pos - centre;
    vec2 w0 = f * (-0.5 + f * (1.0 - 0.5 * f));
    vec2 w1 = 1.0 + f * f * (-2.5 + 1.5 * f);
    vec2 w2 = f * (0.5 + f * (2.0 - 1.5 * f));
    vec2 w3 = f * f * (-0.5 + 0.5 * f);
    vec2 w12 = w1 + w2;
    vec2 tc0 = (centre - 1.0) / u_output_size;
    vec2 tc3 = (centre + 2.0) / u_output_size;
    vec2 tc12 = (centre + w2 / max(w12, 1e-6)) / u_output_size;
    vec4 c = textureLod(u_history, tc12, 0.0);
    vec4 s = textureLod(u_history, vec2(tc12.x, tc0.y), 0.0);
    vec4 w = textureLod(u_history, vec2(tc0.x, tc12.y), 0.0);
    vec4 e = textureLod(u_history, vec2(tc3.x, tc12.y), 0.0);
    vec4 n = textureLod(u_history, vec2(tc12.x, tc3.y), 0.0);
    vec3 sum = s.rgb * (w12.x * w0.y) + w.rgb * (w0.x * w12.y) + c.rgb * (w12.x * w12.y) + e.rgb * (w3.x * w12.y)
             + n.rgb * (w12.x * w3.y);
    float total = w12.x * w0.y + w0.x * w12.y + w12.x * w12.y + w3.x * w12.y + w12.x * w3.y;
    // The history a pixel away on each side, for the sharpen: along each axis, between the centre
    // tap (at about pos) and the side tap, which lies 1 + f before it or 2 - f after it.
    vec2 before = 1.0 + f, after = 2.0 - f;
    vec3 around = (c.rgb + (w.rgb - c.rgb) / before.x) + (c.rgb + (e.rgb - c.rgb) / after.x)
                + (c.rgb + (s.rgb - c.rgb) / before.y) + (c.rgb + (n.rgb - c.rgb) / after.y);
    return HistorySample(sum / total, c.rgb, 0.25 * around);
}

bool finite(vec4 v) {
    return !any(isnan(v)) && !any(isinf(v));
}

// Where this output pixel lies in the current frame: in unjittered render pixels (pr), the
// render texel whose jittered centre lies nearest (a texel centre c shows the unjittered point
// c - jitter), the 2 x 2 texels around the point (their lower-left corner, and the uv that
// gathers them).
const ivec2 CROSS[5] = ivec2[5](ivec2(0, 0), ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1));
const ivec2 QUAD[4] = ivec2[4](ivec2(0, 1), ivec2(1, 1), ivec2(1, 0), ivec2(0, 0));  // a 2 x 2 in textureGather's order

struct Footprint {
    vec2 pr;
    ivec2 nearest;
    ivec2 corner;
    vec2 gather_uv;
};

Footprint footprint() {
    vec2 pr = gl_FragCoord.xy * (u_render_size / u_output_size);
    ivec2 nearest = clamp(ivec2(floor(pr + u_jitter)), ivec2(0), ivec2(u_render_size) - 1);
    return Footprint(pr, nearest, ivec2(floor(pr + u_jitter - 0.5)), (pr + u_jitter) / u_render_size);
}

#ifdef CLASSIFY
// The luma range over the texels the resolve reads: moving, the 2 x 2 around the jittered point
// (one gather); still, the nearest one's cross (two gathers, of the 2 x 2 texels that share the
// nearest one at their corners).
void main() {
    Footprint fp = footprint();
#ifdef HAS_VELOCITY
    vec4 l = textureGather(u_current, fp.gather_uv, 3);
    float lo = min(min(l.x, l.y), min(l.z, l.w)), hi = max(max(l.x, l.y), max(l.z, l.w));
#else
    vec2 at = vec2(fp.nearest);
    vec4 a = textureGather(u_current, at / u_render_size, 3);          // (-1, 0), (0, 0), (0, -1), (-1, -1) of it
    vec4 b = textureGather(u_current, (at + 1.0) / u_render_size, 3);  // (0, 1), (1, 1), (1, 0), (0, 0)
    float lo = min(min(min(a.x, a.y), min(a.z, b.x)), b.z), hi = max(max(max(a.x, a.y), max(a.z, b.x)), b.z);
#endif
    // Not finite (a NaN fails every comparison): the resolve's guard takes it.
    bool keep = hi - lo < u_skip_contrast;
#ifdef WRITE_HISTORY
    vec3 current = texelFetch(u_current, fp.nearest, 0).rgb;
    keep = keep && finite(vec4(current, 0.0));
    out_history = vec4(current, 1.0);
    out_color = vec4(srgb_encode(clamp(current, 0.0, 1.0)), 1.0);
#endif
    gl_FragDepth = keep ? 0.0 : 1.0;
}
#else

// The nearest and the farthest surface among the 2 x 2 texels around the point (one gather):
// their texels and view depths (the nearest's 0: background only; the farthest's BACKGROUND
// where one of them is background).
const float BACKGROUND = 1e38;  // the depth the background counts as: further than any surface

struct Surfaces {
    ivec2 closest;
    float depth;
    ivec2 farthest;
    float far_depth;
};

Surfaces surfaces_around(Footprint fp) {
    vec4 depths = textureGather(u_vdepth, fp.gather_uv, 0);  // texels (0,1), (1,1), (1,0), (0,0) of the 2 x 2
    vec4 inv = mix(vec4(0.0), 1.0 / max(depths, vec4(1e-30)), step(vec4(1e-30), depths));
    int near_k = 0, far_k = 0;
    for (int k = 1; k < 4; ++k) {
        if (inv[k] > inv[near_k]) near_k = k;
        if (inv[k] < inv[far_k]) far_k = k;
    }
    ivec2 limit = ivec2(u_render_size) - 1;
    float depth = inv[near_k] > 0.0 ? 1.0 / inv[near_k] : 0.0;
    return Surfaces(clamp(fp.corner + QUAD[near_k], ivec2(0), limit), depth,
                    clamp(fp.corner + QUAD[far_k], ivec2(0), limit), inv[far_k] > 0.0 ? depths[far_k] : BACKGROUND);
}

// Pull c towards the box's centre until it lies inside the box (Playdead's clip, INSIDE 2016).
vec3 clip_to_box(vec3 centre, vec3 extent, vec3 c) {
    vec3 d = c - centre;
    vec3 unit = abs(d) / max(extent, vec3(1e-6));
    float m = max(unit.x, max(unit.y, unit.z));
    return m > 1.0 ? centre + d / m : c;
}

void main() {
    vec2 q = gl_FragCoord.xy;
    vec2 to_render = u_render_size / u_output_size;
    Footprint fp = footprint();
    vec2 pr = fp.pr;
    ivec2 limit = ivec2(u_render_size) - 1;
    ivec2 nearest = fp.nearest;

    // The current frame around this point: its nearest sample, the clip box's moments, and the
    // Gaussian estimate. Moving, the 2 x 2 texels around the point (one gather per channel: what
    // the resampled history is compared with); still, the nearest texel and its four neighbours,
    // a box centred on the pixel whatever the jitter (a 2 x 2 beside a silhouette that holds only
    // the background would clip away the edge the history has gathered). (The cross while moving
    // too errs as much over an orbit, 0.644x of no AA against 0.642x, and costs more.)
    vec3 m1 = vec3(0.0), m2 = vec3(0.0), lo_c = vec3(1.0), hi_c = vec3(0.0);
    vec3 current = vec3(0.0), smooth_sum = vec3(0.0);
    float smooth_weight = 0.0;
#ifdef HAS_VELOCITY
    const int TAPS = 4;
    vec4 gr = textureGather(u_current, fp.gather_uv, 0);
    vec4 gg = textureGather(u_current, fp.gather_uv, 1);
    vec4 gb = textureGather(u_current, fp.gather_uv, 2);
#else
    const int TAPS = 5;
#endif
    for (int k = 0; k < TAPS; ++k) {
#ifdef HAS_VELOCITY
        vec3 c = vec3(gr[k], gg[k], gb[k]);
        ivec2 t = fp.corner + QUAD[k];
#else
        ivec2 t = clamp(nearest + CROSS[k], ivec2(0), limit);
        vec3 c = texelFetch(u_current, t, 0).rgb;
#endif
        vec3 y = rgb_to_ycocg(c);
        m1 += y;
        m2 += y * y;
        lo_c = min(lo_c, c);
        hi_c = max(hi_c, c);
        vec2 d = (vec2(t) + 0.5 - u_jitter - pr) / to_render;  // output pixels
        float w = exp(-2.29 * dot(d, d));
        smooth_sum += c * w;
        smooth_weight += w;
        if (t == nearest)
            current = c;
    }
    vec2 offset = (vec2(nearest) + 0.5 - u_jitter - pr) / to_render;

    // The nearest surface around this point, not the pixel's own sample: at a silhouette the
    // sample flips between the object and what is behind it from one jitter to the next, the
    // nearest surface does not. Its velocity moves the edge with the object in front.
    Surfaces around = surfaces_around(fp);
    ivec2 closest = around.closest;
    float depth = around.depth;

#ifdef HAS_VELOCITY
    vec2 velocity = texelFetch(u_velocity, closest, 0).rg / to_render;  // output pixels
#else
    vec2 velocity = vec2(0.0);
#endif
    vec2 uv_prev = (q - velocity) / u_output_size;
    bool valid = u_history_valid > 0.5 && all(greaterThanEqual(uv_prev, vec2(0.0))) && all(lessThanEqual(uv_prev, vec2(1.0)));

    // Disocclusion: the depths the previous camera saw the surfaces around this point at (the
    // nearest and the farthest of the 2 x 2), against the previous frame's depths of the 2 x 2
    // texels around where it was (its jittered frame's, as this frame's are): the history holds
    // if the two ranges overlap. At a silhouette both hold both sides whatever the jitter; over a
    // disoccluded area the previous texels all hold the surface that left, nearer than any now.
    HistorySample h = history_sample(uv_prev);
    if (depth > 0.0 && u_prev_depth_valid > 0.5) {
        vec2 then = uv_prev * u_prev_render_size + u_prev_jitter;  // previous render pixels, jittered
        vec4 d4 = textureGather(u_prev_vdepth, then / vec2(textureSize(u_prev_vdepth, 0)), 0);
        d4 = mix(vec4(BACKGROUND), d4, step(vec4(1e-30), d4));
        float lo = min(min(d4.x, d4.y), min(d4.z, d4.w)), hi = max(max(d4.x, d4.y), max(d4.z, d4.w));
        float near_then = dot(reconstruct_position(vec2(closest) + 0.5, depth) + u_cam_delta, u_prev_forward);
        float far_then = around.far_depth < BACKGROUND
            ? dot(reconstruct_position(vec2(around.farthest) + 0.5, around.far_depth) + u_cam_delta, u_prev_forward) : BACKGROUND;
        valid = valid && near_then <= hi * (1.0 + u_depth_tolerance) && far_then >= lo * (1.0 - u_depth_tolerance);
    }  // (no surface near: the background, which the clip box alone keeps from ghosting)
    valid = valid && finite(vec4(h.color + h.sides, 0.0));

    vec3 mean = m1 / float(TAPS);
    vec3 deviation = sqrt(max(m2 / float(TAPS) - mean * mean, vec3(0.0)));
    vec3 clipped = u_clip_gamma > 0.0  // 0: no clip (for comparison: what the clip keeps away)
        ? ycocg_to_rgb(clip_to_box(mean, u_clip_gamma * deviation, rgb_to_ycocg(max(h.color, vec3(0.0))))) : h.color;

    // The current sample's weight: full within a pixel's half-diagonal of the output pixel (at
    // render scale 1 always), falling off beyond it. Where the history is resampled between its
    // texels (a fractional motion), resampling blurs it, and more so the older it is: there the
    // current frame weighs more (u_motion_alpha at half a texel) and is the Gaussian of its
    // samples (Karis 2014's Blackman-Harris fit) rather than its nearest sample, whose error from
    // one jitter to the next would then show.
    vec2 frac_v = abs(velocity - round(velocity));
    float resampled = 4.0 * max(frac_v.x * (1.0 - frac_v.x), frac_v.y * (1.0 - frac_v.y));
    float alpha = mix(u_alpha, max(u_alpha, u_motion_alpha), resampled) * exp(-2.29 * max(dot(offset, offset) - 0.5, 0.0));
    vec3 smooth_current = smooth_sum / max(smooth_weight, 1e-6);
    vec3 resolved = valid ? mix(clipped, mix(current, smooth_current, resampled), alpha) : smooth_current;
    resolved = clamp(resolved, 0.0, 1.0);
    vec4 result = vec4(resolved, 1.0);
    bool ok = finite(result);
    out_history = ok ? result : vec4(current, 1.0);

    // The picture: the resolve, lightly sharpened with the history's own neighbourhood (the
    // Catmull-Rom's side taps, a pixel or so away: no extra fetch), clamped to the range of the
    // current neighbourhood and the resolve so that it cannot ring. The history stays unsharpened,
    // or the sharpening would compound.
    vec3 detail = valid ? h.centre - h.sides : vec3(0.0);
    vec3 shown = clamp(resolved + u_sharpen * detail, min(lo_c, resolved), max(hi_c, resolved));
    out_color = vec4(srgb_encode(ok ? shown : current), 1.0);
}
#endif
