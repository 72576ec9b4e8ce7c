#version 430 core
// Luma-edge antialiasing in the manner of FXAA 3.11's quality path (Lottes, NVIDIA 2011):
// find the local contrast, decide whether the edge runs horizontally or vertically, walk along
// it both ways until the luma changes, and blend across the edge by how far the pixel is from
// the nearer end; a sub-pixel term softens single-pixel features. Runs on the tone-mapped,
// sRGB-encoded image, whose luma is close to what the eye sees as contrast.
//
// With the mask (aa.mode = mask), only pixels on or next to geometric edges of the G-buffer
// (edge_mask.frag) are processed: textures and shading away from silhouettes and creases stay
// exactly as they were. Built with GROW_MASK, this file makes that mask a depth target (1 where a
// pixel's 3x3 neighbourhood holds an edge, since FXAA reads the neighbours of an edge pixel),
// and the FXAA draw is depth-tested against it: on software GL only a depth test skips the work
// of the other pixels (viewer/render/passes/antialias.py).

uniform sampler2D u_ldr;  // linear filtering, clamped
uniform sampler2D u_edges;  // GROW_MASK: geometric edges (edge_mask.frag)
uniform vec2 u_rcp;       // 1 / image size

out vec4 out_color;

#ifdef GROW_MASK
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float edge = 0.0;
    ivec2 size = textureSize(u_edges, 0) - 1;
    for (int y = -1; y <= 1; ++y)
        for (int x = -1; x <= 1; ++x) edge = max(edge, texelFetch(u_edges, clamp(px + ivec2(x, y), ivec2(0), size), 0).r);
    gl_FragDepth = edge < 0.5 ? 0.0 : 1.0;
    out_color = vec4(0.0);
}
#else

const float EDGE_THRESHOLD = 0.166;
const float EDGE_THRESHOLD_MIN = 0.0833;
const float SUBPIX = 0.75;
const int STEPS = 12;
const float STEP[STEPS] = float[](1.0, 1.0, 1.0, 1.0, 1.0, 1.5, 2.0, 2.0, 2.0, 2.0, 4.0, 8.0);

float luma(vec3 c) {
    return dot(c, vec3(0.299, 0.587, 0.114));
}

float luma_at(vec2 uv) {
    return luma(textureLod(u_ldr, uv, 0.0).rgb);
}

float luma_px(ivec2 p) {
    return luma(texelFetch(u_ldr, clamp(p, ivec2(0), textureSize(u_ldr, 0) - 1), 0).rgb);
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 rgb_m = texelFetch(u_ldr, px, 0);
    vec2 pos = gl_FragCoord.xy * u_rcp;
    // "N" is y - 1, as in the original; the walk is symmetric, so the orientation does not matter.
    float m = luma(rgb_m.rgb);
    float n = luma_px(px + ivec2(0, -1)), s = luma_px(px + ivec2(0, 1));
    float w = luma_px(px + ivec2(-1, 0)), e = luma_px(px + ivec2(1, 0));
    float max_l = max(max(max(n, s), max(w, e)), m);
    float min_l = min(min(min(n, s), min(w, e)), m);
    float range = max_l - min_l;
    if (range < max(EDGE_THRESHOLD_MIN, max_l * EDGE_THRESHOLD)) { out_color = rgb_m; return; }

    float nw = luma_px(px + ivec2(-1, -1)), ne = luma_px(px + ivec2(1, -1));
    float sw = luma_px(px + ivec2(-1, 1)), se = luma_px(px + ivec2(1, 1));
    float edge_horz = abs(-2.0 * w + nw + sw) + 2.0 * abs(-2.0 * m + n + s) + abs(-2.0 * e + ne + se);
    float edge_vert = abs(-2.0 * s + sw + se) + 2.0 * abs(-2.0 * m + w + e) + abs(-2.0 * n + nw + ne);
    bool horz_span = edge_horz >= edge_vert;
    float length_sign = horz_span ? u_rcp.y : u_rcp.x;
    float subpix_a = 2.0 * (n + s + w + e) + (nw + ne + sw + se);  // before n and s are swapped below
    if (!horz_span) { n = w; s = e; }
    float gradient_n = n - m, gradient_s = s - m;
    bool pair_n = abs(gradient_n) >= abs(gradient_s);
    float gradient = max(abs(gradient_n), abs(gradient_s));
    if (pair_n) length_sign = -length_sign;
    float subpix_c = clamp(abs(subpix_a / 12.0 - m) / range, 0.0, 1.0);

    vec2 pos_b = pos;
    vec2 step_dir = horz_span ? vec2(u_rcp.x, 0.0) : vec2(0.0, u_rcp.y);
    if (horz_span) pos_b.y += length_sign * 0.5; else pos_b.x += length_sign * 0.5;
    float luma_nn = (pair_n ? n : s) + m;
    float gradient_scaled = gradient * 0.25;
    bool m_below = m - luma_nn * 0.5 < 0.0;

    vec2 pos_n = pos_b - step_dir * STEP[0];
    vec2 pos_p = pos_b + step_dir * STEP[0];
    float end_n = luma_at(pos_n) - luma_nn * 0.5;
    float end_p = luma_at(pos_p) - luma_nn * 0.5;
    bool done_n = abs(end_n) >= gradient_scaled;
    bool done_p = abs(end_p) >= gradient_scaled;
    for (int i = 1; i < STEPS && !(done_n && done_p); ++i) {
        if (!done_n) { pos_n -= step_dir * STEP[i]; end_n = luma_at(pos_n) - luma_nn * 0.5; done_n = abs(end_n) >= gradient_scaled; }
        if (!done_p) { pos_p += step_dir * STEP[i]; end_p = luma_at(pos_p) - luma_nn * 0.5; done_p = abs(end_p) >= gradient_scaled; }
    }
    float dst_n = horz_span ? pos.x - pos_n.x : pos.y - pos_n.y;
    float dst_p = horz_span ? pos_p.x - pos.x : pos_p.y - pos.y;
    bool direction_n = dst_n < dst_p;
    float dst = min(dst_n, dst_p);
    bool good_span = direction_n ? ((end_n < 0.0) != m_below) : ((end_p < 0.0) != m_below);
    float pixel_offset = good_span ? 0.5 - dst / (dst_n + dst_p) : 0.0;
    float subpix_f = (3.0 - 2.0 * subpix_c) * subpix_c * subpix_c;
    float offset = max(pixel_offset, subpix_f * subpix_f * SUBPIX);
    if (horz_span) pos.y += offset * length_sign; else pos.x += offset * length_sign;
    out_color = vec4(textureLod(u_ldr, pos, 0.0).rgb, rgb_m.a);
}
#endif
