// Geometric edges from the G-buffer: where depth or normals are discontinuous. Depth is tested
// on 1/z, which is linear across a plane in screen space, so a floor seen at a grazing angle is
// not an edge; a change from geometry to sky always is. The AA mask computes it on geometry
// pixels only (depth-tested: a silhouette is marked on its geometry side, and the AA pass's
// one-pixel growth takes in the sky side); the aa_mask view shows that mask.

uniform float u_depth_edge;   // relative jump of the second difference of 1/z
uniform float u_normal_edge;  // a neighbour whose normal's cosine falls below this makes an edge

float inv_depth(ivec2 p) {
    float d = texelFetch(gb_vdepth_tex, clamp(p, ivec2(0), textureSize(gb_vdepth_tex, 0) - 1), 0).r;
    return d > 0.0 ? 1.0 / d : 0.0;
}

bool is_edge(ivec2 p) {
    float c = inv_depth(p);
    float l = inv_depth(p - ivec2(1, 0)), r = inv_depth(p + ivec2(1, 0));
    float d = inv_depth(p - ivec2(0, 1)), u = inv_depth(p + ivec2(0, 1));
    bool sky = c == 0.0;
    if (sky != (l == 0.0) || sky != (r == 0.0) || sky != (d == 0.0) || sky != (u == 0.0)) return true;
    if (sky) return false;
    if (abs(l + r - 2.0 * c) > u_depth_edge * c || abs(d + u - 2.0 * c) > u_depth_edge * c) return true;
    vec3 n = decode_normal(texelFetch(gb_normal_tex, p, 0).rg);
    ivec2 size = textureSize(gb_normal_tex, 0) - 1;
    for (int k = 0; k < 4; ++k) {
        ivec2 q = clamp(p + ivec2[4](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1))[k], ivec2(0), size);
        if (dot(n, decode_normal(texelFetch(gb_normal_tex, q, 0).rg)) < u_normal_edge) return true;
    }
    return false;
}
