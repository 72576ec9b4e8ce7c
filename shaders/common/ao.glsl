// Shared by the AO passes: the falloff, and the surface at a full-resolution pixel.
//
// Both screen-space methods estimate the same number as the ray-traced reference:
//   AO(p) = 1 - (1/pi) * integral over the hemisphere of V(p,w) W(d/R) cos(theta) dw,
// with W(x) = 1 - x^2 (zero beyond R) and V = 1 where geometry is hit at d < R.

uniform float u_radius;   // R, world units
uniform float u_scale;    // AO target resolution / frame resolution (1 or 0.5)
uniform float u_power;    // ssao.power: the estimate raised to it (XeGTAO's final value power; 1 = none)

// The estimate as the pass writes it: AO^power, a correction fitted against the ray-traced
// reference (viewer bench ao --tune) for what screen space cannot see.
float final_ao(float ao) {
    return pow(clamp(ao, 0.0, 1.0), u_power);
}

float falloff(float x) {
    return clamp(1.0 - x * x, 0.0, 1.0);
}

// The full-resolution pixel this AO texel stands for.
ivec2 frame_pixel() {
    return ivec2(floor(gl_FragCoord.xy / u_scale));
}

bool on_screen(vec2 px) {
    return all(greaterThanEqual(px, vec2(0.0))) && all(lessThan(px, u_viewport));
}

// Camera-relative position of the surface seen at a pixel, and its view depth in w (0 = sky).
vec4 surface_at(vec2 px) {
    ivec2 ip = ivec2(px);
    float vd = texelFetch(gb_vdepth_tex, ip, 0).r;
    if (vd <= 0.0) return vec4(0.0);
    return vec4(reconstruct_position(vec2(ip) + 0.5, vd), vd);
}

// The geometric normal of the surface at a pixel, rebuilt from depth: the cross product of the
// position differences to the neighbours, taking on each axis the side whose depth is closer
// (so that silhouettes do not tilt it). Normal maps leave it alone, which keeps their detail
// from tilting the AO hemisphere into the surface itself.
vec3 geometric_normal(ivec2 px, vec3 P) {
    vec4 r = surface_at(vec2(px + ivec2(1, 0)));
    vec4 l = surface_at(vec2(px - ivec2(1, 0)));
    vec4 u = surface_at(vec2(px + ivec2(0, 1)));
    vec4 d = surface_at(vec2(px - ivec2(0, 1)));
    vec3 dx = (r.w > 0.0 && (l.w <= 0.0 || abs(length(r.xyz) - length(P)) < abs(length(l.xyz) - length(P)))) ? r.xyz - P : P - l.xyz;
    vec3 dy = (u.w > 0.0 && (d.w <= 0.0 || abs(length(u.xyz) - length(P)) < abs(length(d.xyz) - length(P)))) ? u.xyz - P : P - d.xyz;
    vec3 n = cross(dx, dy);
    float len = length(n);
    if (len <= 0.0 || (r.w <= 0.0 && l.w <= 0.0) || (u.w <= 0.0 && d.w <= 0.0)) return vec3(0.0);
    n /= len;
    return dot(n, P) > 0.0 ? -n : n;  // towards the camera (camera-relative: the camera is at 0)
}
