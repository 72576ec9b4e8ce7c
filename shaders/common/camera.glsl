// Camera-relative rendering: world axes, origin at the camera. The CPU builds every matrix in
// float64 and removes the camera position before converting to float32, so that scenes far
// from the origin keep their precision. Perspective and orthographic projections both go
// through the functions below; no other shader code may assume one of them.

uniform mat3 u_view_rot;    // world -> view rotation
uniform vec4 u_proj;        // (P00, P11, c_x, c_y): view x = (ndc x + c_x) / P00 * s, s = depth or 1 (ortho)
uniform vec2 u_viewport;    // size in pixels of the target being written
uniform float u_near;
uniform float u_far;        // 1e30 for an infinite far plane
uniform float u_ortho;      // 1 for an orthographic camera, else 0

// The per-axis scale of view x, y with depth: depth in perspective, 1 orthographic.
float lateral_scale(float view_depth) {
    return mix(view_depth, 1.0, u_ortho);
}

// View-space position of a fragment at a linear view depth.
vec3 view_position(vec2 frag_xy, float view_depth) {
    vec2 ndc = frag_xy / u_viewport * 2.0 - 1.0;
    return vec3((ndc + u_proj.zw) / u_proj.xy * lateral_scale(view_depth), -view_depth);
}

// Camera-relative world position from a linear view depth.
vec3 reconstruct_position(vec2 frag_xy, float view_depth) {
    return transpose(u_view_rot) * view_position(frag_xy, view_depth);
}

// Unit direction from a camera-relative point towards the eye (for an orthographic camera the
// same everywhere: the view axis).
vec3 view_direction(vec3 rel) {
    vec3 back = vec3(u_view_rot[0][2], u_view_rot[1][2], u_view_rot[2][2]);  // view +Z in world
    return u_ortho > 0.5 ? back : normalize(-rel);
}

// Camera-relative world position -> (pixel x, pixel y, linear view depth) in the frame's pixels.
vec3 project_to_pixel(vec3 rel) {
    vec3 v = u_view_rot * rel;
    float depth = -v.z;
    vec2 ndc = v.xy * u_proj.xy / lateral_scale(depth) - u_proj.zw;
    return vec3((ndc * 0.5 + 0.5) * u_viewport, depth);
}

// Pixels that one world unit spans vertically at a view depth.
float pixels_per_unit(float view_depth) {
    return u_proj.y * 0.5 * u_viewport.y / lateral_scale(view_depth);
}
