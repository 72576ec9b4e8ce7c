// Shadows of the key directional light from its cascaded shadow map (viewer/render/lighting/shadow_fit.py,
// viewer/render/passes/shadows.py). Needs common/camera.glsl. Without SHADOWS everything is lit.
//
// Each cascade is one column of a depth atlas. A receiver picks its cascade by view depth (no
// branch), moves out along its normal by `u_normal_offset` texels (normal offset), compares with
// a depth bias that grows with its slope to the light (slope-scaled bias), and filters with
// hardware-compared bilinear taps (PCF): SHADOW_TAPS 1 (one tap, nearest or bilinear), 4 (a 3x3
// texel footprint) or 9 (4x4).

#ifdef SHADOWS
uniform sampler2DShadow u_shadow_map;
uniform mat4 u_shadow_view;           // camera-relative world -> (light x, light y, stored depth, 1)
uniform vec4 u_cascade_uv[4];         // per cascade: light x, y -> atlas u, v (scale x, y, offset x, y)
uniform vec4 u_cascade_far;           // view depth where each cascade ends
uniform vec4 u_cascade_texel;         // world units per texel
uniform float u_shadow_depth_range;   // world units from stored depth 0 to 1
uniform int u_cascades;
uniform vec2 u_shadow_texel_uv;       // one texel of the atlas in uv
uniform float u_slope_bias;           // texels of depth per unit of tan(theta)
uniform float u_normal_offset;        // texels
uniform float u_depth_sign;           // +1: stored depth grows away from the light; -1: reversed Z
uniform vec4 u_shadow_kernel;         // (cos, sin) of the taps' turn, (x, y) their shift in texels: a new
                                      // kernel each frame of a still image or TAA, identity otherwise

float shadow_visibility(vec3 P, vec3 N, vec3 L, float view_depth) {
    // The cascade as a one-hot vector: no dynamic indexing (dear on software GL).
    float i = min(dot(step(u_cascade_far, vec4(view_depth)), vec4(1.0)), float(u_cascades - 1));
    vec4 pick = vec4(equal(vec4(i), vec4(0.0, 1.0, 2.0, 3.0)));
    float texel = dot(u_cascade_texel, pick);
    vec4 to_uv = u_cascade_uv[0] * pick.x + u_cascade_uv[1] * pick.y + u_cascade_uv[2] * pick.z + u_cascade_uv[3] * pick.w;
    float n_dot_l = clamp(dot(N, L), 0.0, 1.0);
    float tan_theta = sqrt(max(1.0 - n_dot_l * n_dot_l, 0.0)) / max(n_dot_l, 0.125);  // at most ~8
    vec4 ls = u_shadow_view * vec4(P + N * (u_normal_offset * texel), 1.0);
    vec3 s = vec3(ls.xy * to_uv.xy + to_uv.zw, ls.z);
    float bias = texel * (0.5 + u_slope_bias * tan_theta) / u_shadow_depth_range;
    float ref = s.z - u_depth_sign * bias;  // moved towards the light
    // The kernel turned and shifted for this frame: frames averaged (refinement, TAA) sample the
    // map at new positions and smooth its texel steps.
    mat2 turn = mat2(u_shadow_kernel.x, u_shadow_kernel.y, -u_shadow_kernel.y, u_shadow_kernel.x);
    s.xy += u_shadow_kernel.zw * u_shadow_texel_uv;
#if SHADOW_TAPS == 1
    float lit = texture(u_shadow_map, vec3(s.xy, ref));
#elif SHADOW_TAPS == 4
    float lit = 0.0;
    for (int k = 0; k < 4; ++k) {
        vec2 corner = vec2(float(k & 1), float(k >> 1)) - 0.5;  // (-+0.5, -+0.5) texels
        lit += texture(u_shadow_map, vec3(s.xy + (turn * corner) * u_shadow_texel_uv, ref));
    }
    lit *= 0.25;
#else
    float lit = 0.0;
    for (int y = -1; y <= 1; ++y) {
        for (int x = -1; x <= 1; ++x) {
            lit += texture(u_shadow_map, vec3(s.xy + (turn * vec2(x, y)) * u_shadow_texel_uv, ref));
        }
    }
    lit *= 1.0 / 9.0;
#endif
    // Outside its cascade's column (beyond the casters' bounds): lit, as nothing there casts.
    float column = 1.0 / float(u_cascades);
    float lo = i * column + 2.0 * u_shadow_texel_uv.x;
    float hi = (i + 1.0) * column - 2.0 * u_shadow_texel_uv.x;
    float inside = step(lo, s.x) * step(s.x, hi) * step(0.0, s.y) * step(s.y, 1.0);
    return mix(1.0, lit, inside);
}
#endif
