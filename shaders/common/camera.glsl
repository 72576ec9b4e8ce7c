// Camera-relative rendering: world axes, origin at the camera. The CPU builds every matrix in
// float64 and removes the camera position before converting to float32, so that scenes far
// from the origin keep their precision.

uniform mat3 u_view_rot;    // world -> view rotation
uniform vec4 u_proj;        // (P[0][0], P[1][1], P[0][2], P[1][2]) of the projection
uniform vec2 u_viewport;    // size in pixels of the target being written
uniform float u_near;
uniform float u_far;

// View-space direction through a fragment, scaled so that its z is -1.
vec3 view_ray(vec2 frag_xy) {
    vec2 ndc = frag_xy / u_viewport * 2.0 - 1.0;
    return vec3((ndc.x + u_proj.z) / u_proj.x, (ndc.y + u_proj.w) / u_proj.y, -1.0);
}

// Camera-relative world position from a linear view depth.
vec3 reconstruct_position(vec2 frag_xy, float view_depth) {
    return transpose(u_view_rot) * (view_ray(frag_xy) * view_depth);
}

// Camera-relative world position -> (pixel x, pixel y, linear view depth) in the frame's pixels.
vec3 project_to_pixel(vec3 rel) {
    vec3 v = u_view_rot * rel;
    float depth = -v.z;
    vec2 ndc = vec2(u_proj.x * v.x + u_proj.z * v.z, u_proj.y * v.y + u_proj.w * v.z) / depth;
    return vec3((ndc * 0.5 + 0.5) * u_viewport, depth);
}
