#version 430 core
// SMAA 1x in the manner of Jimenez et al. 2012 (morphological AA: find edges, classify their
// shapes, blend across them by the area under the reconstructed boundary), in three stages,
// each a full-screen draw (viewer/render/passes/antialias.py, aa.mode = smaa):
//   EDGES    luma edges of the tone-mapped image, kept where they are at least half the strongest
//            contrast around them (local contrast adaptation); r: an edge on the pixel's left,
//            g: on its top. Also a depth mask: 1 where the pixel has an edge of its own (it needs
//            weights), 0.5 where only its right or bottom neighbour has one (it needs blending).
//   WEIGHTS  at an edge pixel, depth-tested to the pixels of value 1: search along each of its
//            edges to both ends (at most MAX_DISTANCE pixels), read the crossing edges there, and
//            look the blend weights up in the area texture (viewer/render/gpu/smaa_area.py, float64).
//   BLEND    depth-tested to the pixels of value >= 0.5: each pixel takes of its neighbours
//            across its edges the weights found for them, in linear light; the horizontal or the
//            vertical pair, whichever weighs more.
// Pixel coordinates are GL's: y grows upwards, so a pixel's "top" neighbour is at y + 1.
// Not done: diagonal patterns and corner sharpening (SMAA's additions to MLAA), and the search
// texture: it reads two edges with one bilinear fetch, which costs llvmpipe what two fetches do.

#include "common/color.glsl"

uniform sampler2D u_ldr;      // the tone-mapped, sRGB-encoded image (EDGES, BLEND)
uniform sampler2D u_edges;    // EDGES' output (WEIGHTS)
uniform sampler2D u_area;     // the area texture, RG16F (WEIGHTS)
uniform sampler2D u_weights;  // WEIGHTS' output (BLEND)
uniform float u_threshold;    // luma step that counts as an edge

#ifndef MAX_DISTANCE
#define MAX_DISTANCE 32
#endif

ivec2 g_size;

float luma_at(ivec2 p) {
    vec3 c = texelFetch(u_ldr, clamp(p, ivec2(0), g_size - 1), 0).rgb;
    return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

#if defined(EDGES)
out vec2 out_edges;

void main() {
    g_size = textureSize(u_ldr, 0);
    ivec2 p = ivec2(gl_FragCoord.xy);
    float l = luma_at(p);
    float left = luma_at(p - ivec2(1, 0)), top = luma_at(p + ivec2(0, 1));
    vec2 delta = abs(vec2(l - left, l - top));
    delta *= vec2(greaterThan(ivec2(p.x, g_size.y - 1 - p.y), ivec2(0)));  // no edge against the clamped border
    vec2 edges = step(vec2(u_threshold), delta);
    // Local contrast adaptation: a weak edge beside a much stronger one is not an edge.
    float right = abs(l - luma_at(p + ivec2(1, 0))), bottom = abs(l - luma_at(p - ivec2(0, 1)));
    float far_left = abs(left - luma_at(p - ivec2(2, 0))), far_top = abs(top - luma_at(p + ivec2(0, 2)));
    float strongest = max(max(max(delta.x, delta.y), max(right, bottom)), max(far_left, far_top));
    edges *= step(vec2(strongest), 2.0 * delta);
    out_edges = edges;
    // The neighbours' edges towards this pixel, unadapted (a superset: blending a pixel with zero
    // weights changes nothing).
    bool from_neighbours = (p.x + 1 < g_size.x && right >= u_threshold) || (p.y > 0 && bottom >= u_threshold);
    gl_FragDepth = max(edges.x, edges.y) > 0.5 ? 1.0 : (from_neighbours ? 0.5 : 0.0);
}

#elif defined(WEIGHTS)
out vec4 out_weights;  // r, g: this pixel's top edge; b, a: its left edge (what each side takes)

vec2 E(int x, int y) {
    if (x < 0 || y < 0 || x >= g_size.x || y >= g_size.y) return vec2(0.0);
    return texelFetch(u_edges, ivec2(x, y), 0).rg;
}

vec2 area(int code_a, int d_a, int code_b, int d_b) {
    return texelFetch(u_area, ivec2(code_a * (MAX_DISTANCE + 1) + d_a, code_b * (MAX_DISTANCE + 1) + d_b), 0).rg;
}

// The crossing code at an end (viewer/render/gpu/smaa_area.py): 1 a crossing edge on p's side, 2 on
// the other side, 3 both. A step of a slanted boundary is a crossing one pixel long after which
// the edge goes on one row (or column) over (`*_goes_on`). A crossing that goes on beyond the
// step (`*_beyond`), or after which no edge goes on, may as well be the side of a corner or a
// curve turning straight, which should stay sharp: codes 4 and 5 give such ends half a step's
// height (in the spirit of SMAA's corner detection).
int step_code(float p_side, float p_beyond, float p_goes_on, float other_side, float other_beyond, float other_goes_on) {
    bool p = p_side > 0.5, other = other_side > 0.5;
    if (p && other) return 3;
    if (p) return (p_beyond > 0.5 || p_goes_on < 0.5) ? 4 : 1;
    if (other) return (other_beyond > 0.5 || other_goes_on < 0.5) ? 5 : 2;
    return 0;
}

// The edge on top of p: between row y (p's side) and row y + 1; ends along x.
vec2 horizontal(ivec2 p) {
    int y = p.y;
    int xa = p.x;
    for (int i = 0; i < MAX_DISTANCE; ++i) {
        bool crossing = E(xa, y).r > 0.5 || E(xa, y + 1).r > 0.5;
        if (crossing || E(xa - 1, y).g < 0.5) break;
        --xa;
    }
    int xb = p.x;
    for (int i = 0; i < MAX_DISTANCE; ++i) {
        bool crossing = E(xb + 1, y).r > 0.5 || E(xb + 1, y + 1).r > 0.5;
        if (crossing || E(xb + 1, y).g < 0.5) break;
        ++xb;
    }
    // A step on p's side goes on along row y - 1, one on the other side along row y + 1.
    int code_a = step_code(E(xa, y).r, E(xa, y - 1).r, E(xa - 1, y - 1).g, E(xa, y + 1).r, E(xa, y + 2).r, E(xa - 1, y + 1).g);
    int code_b = step_code(E(xb + 1, y).r, E(xb + 1, y - 1).r, E(xb + 1, y - 1).g,
                           E(xb + 1, y + 1).r, E(xb + 1, y + 2).r, E(xb + 1, y + 1).g);
    return area(code_a, p.x - xa, code_b, xb - p.x);
}

// The edge on the left of p: between column x (p's side) and column x - 1; ends along y.
vec2 vertical(ivec2 p) {
    int x = p.x;
    int ya = p.y;
    for (int i = 0; i < MAX_DISTANCE; ++i) {
        bool crossing = E(x, ya - 1).g > 0.5 || E(x - 1, ya - 1).g > 0.5;
        if (crossing || E(x, ya - 1).r < 0.5) break;
        --ya;
    }
    int yb = p.y;
    for (int i = 0; i < MAX_DISTANCE; ++i) {
        bool crossing = E(x, yb).g > 0.5 || E(x - 1, yb).g > 0.5;
        if (crossing || E(x, yb + 1).r < 0.5) break;
        ++yb;
    }
    // A step on p's side goes on along column x + 1, one on the other side along column x - 1.
    int code_a = step_code(E(x, ya - 1).g, E(x + 1, ya - 1).g, E(x + 1, ya - 1).r,
                           E(x - 1, ya - 1).g, E(x - 2, ya - 1).g, E(x - 1, ya - 1).r);
    int code_b = step_code(E(x, yb).g, E(x + 1, yb).g, E(x + 1, yb + 1).r, E(x - 1, yb).g, E(x - 2, yb).g, E(x - 1, yb + 1).r);
    return area(code_a, p.y - ya, code_b, yb - p.y);
}

void main() {
    g_size = textureSize(u_edges, 0);
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec2 e = E(p.x, p.y);
    out_weights = vec4(e.g > 0.5 ? horizontal(p) : vec2(0.0), e.r > 0.5 ? vertical(p) : vec2(0.0));
}

#elif defined(BLEND)
out vec4 out_color;

vec3 linear_at(ivec2 p) {
    return srgb_decode(texelFetch(u_ldr, clamp(p, ivec2(0), g_size - 1), 0).rgb);
}

void main() {
    g_size = textureSize(u_ldr, 0);
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 w = texelFetch(u_weights, p, 0);
    float top = w.r, left = w.b;
    float bottom = p.y > 0 ? texelFetch(u_weights, p - ivec2(0, 1), 0).g : 0.0;
    float right = p.x + 1 < g_size.x ? texelFetch(u_weights, p + ivec2(1, 0), 0).a : 0.0;
    vec3 c = linear_at(p);
    vec3 across;
    float taken;
    if (top + bottom >= left + right) {
        across = top * linear_at(p + ivec2(0, 1)) + bottom * linear_at(p - ivec2(0, 1));
        taken = top + bottom;
    } else {
        across = left * linear_at(p - ivec2(1, 0)) + right * linear_at(p + ivec2(1, 0));
        taken = left + right;
    }
    out_color = vec4(srgb_encode(c * (1.0 - taken) + across), 1.0);
}
#endif
