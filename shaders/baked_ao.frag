#version 430 core
// Baked AO: where this fragment is the surface the G-buffer holds (its view depth matches the
// G-buffer's within a relative tolerance: no depth-test state to match between two programs), the
// lightmap's AO, combined with screen-space AO (the smaller of the two) where that ran: the AO of
// moving meshes then still darkens the still ones. COPY: the screen-space AO (or 1) everywhere
// first, for the pixels no still mesh covers.

uniform sampler2D u_lightmap;  // baked AO, bilinear
uniform sampler2D u_ao;        // screen-space AO at any resolution, or a white stand-in
uniform sampler2D u_vdepth;    // the G-buffer's linear view depth
uniform vec2 u_size;           // the render size

#ifndef COPY
in vec2 v_lightmap_uv;
in float v_view_depth;
#endif

out float out_ao;

void main() {
    vec2 uv = gl_FragCoord.xy / u_size;
    float screen = texture(u_ao, uv).r;
#ifdef COPY
    out_ao = screen;
#else
    float depth = texelFetch(u_vdepth, ivec2(gl_FragCoord.xy), 0).r;
    if (abs(v_view_depth - depth) > 1e-3 * depth) discard;  // a surface behind the visible one
    out_ao = min(texture(u_lightmap, v_lightmap_uv).r, screen);
#endif
}
