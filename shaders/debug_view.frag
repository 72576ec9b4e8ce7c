#version 430 core
// Debug views: one target as display-ready colours. `u_source` is the target the view shows
// (viewer/render/graph/views.py), `u_source2` a second one where a mode compares two. The gbuffer
// overlay draws this shader once per tile, with that tile's view.

#include "common/color.glsl"
#include "common/gbuffer.glsl"
#include "common/camera.glsl"
#include "gbuffer_samplers"

uniform int u_mode;
uniform ivec2 u_src_size;     // size of the source targets
uniform ivec4 u_tile;         // xy: tile origin, zw: tile size, in pixels of the output
uniform sampler2D u_source;   // what the view shows
uniform sampler2D u_source2;  // MODE_AO_ERROR: the AO lighting uses
uniform float u_error_range;
uniform float u_max_length;   // motion blur's longest blur, pixels
uniform vec3 u_bounds_min;    // scene bounds, camera-relative
uniform vec3 u_bounds_size;
uniform float u_exposure;
uniform int u_tonemap;
uniform float u_heat_max;

out vec4 out_color;

void main() {
    vec2 local = (gl_FragCoord.xy - vec2(u_tile.xy)) / vec2(u_tile.zw);
    ivec2 px = clamp(ivec2(local * vec2(u_src_size)), ivec2(0), u_src_size - 1);
    vec2 uv = (vec2(px) + 0.5) / vec2(u_src_size);  // for sources at another resolution (AO, bloom)
    float vdepth = texelFetch(gb_vdepth_tex, px, 0).r;
    bool bg = vdepth <= 0.0;
    vec3 c = vec3(0.0);
    if (u_mode == MODE_COLOR) {
        c = texelFetch(u_source, px, 0).rgb;
    } else if (u_mode == MODE_ALBEDO) {
        c = bg ? vec3(0.0) : texelFetch(u_source, px, 0).rgb;
    } else if (u_mode == MODE_NORMAL) {
        c = bg ? vec3(0.0) : decode_normal(texelFetch(u_source, px, 0).rg) * 0.5 + 0.5;
    } else if (u_mode == MODE_DEPTH) {
        // An infinite far plane (u_far 1e30) is shown as 1 - near / depth.
        float shade = u_far > 1e29 ? 1.0 - u_near / vdepth : (vdepth - u_near) / (u_far - u_near);
        c = vec3(bg ? 1.0 : clamp(shade, 0.0, 1.0));
    } else if (u_mode == MODE_POSITION) {
        // Rebuilt from depth exactly as lighting does it (u_viewport = source size), shown
        // within the scene's bounds.
        vec3 p = reconstruct_position(vec2(px) + 0.5, vdepth);
        c = bg ? vec3(0.0) : clamp((p - u_bounds_min) / u_bounds_size, 0.0, 1.0);
    } else if (u_mode == MODE_METALLIC) {
        c = bg ? vec3(0.0) : vec3(texelFetch(u_source, px, 0).r);
    } else if (u_mode == MODE_ROUGHNESS) {
        c = bg ? vec3(0.0) : vec3(texelFetch(u_source, px, 0).g);
    } else if (u_mode == MODE_EMISSIVE) {
        c = bg ? vec3(0.0) : srgb_encode(tonemap(texelFetch(u_source, px, 0).rgb * u_exposure, u_tonemap));
    } else if (u_mode == MODE_LIGHTS) {
        float n = texelFetch(u_source, px, 0).r;
        c = n > 0.0 ? heat(n / u_heat_max) : vec3(0.0);
    } else if (u_mode == MODE_BLOOM) {
        c = srgb_encode(tonemap(texture(u_source, uv).rgb, u_tonemap));
    } else if (u_mode == MODE_AA_MASK) {
        c = vec3(texelFetch(u_source, px, 0).r);
    } else if (u_mode == MODE_VELOCITY) {
        // Direction as hue, length (up to motion_blur.max_length) as brightness.
        vec2 v = texelFetch(u_source, px, 0).rg;
        float len = clamp(length(v) / u_max_length, 0.0, 1.0);
        float a = atan(v.y, v.x) / 6.28318530718 + 0.5;
        c = bg ? vec3(0.0) : len * clamp(abs(fract(a + vec3(0.0, 2.0, 1.0) / 3.0) * 6.0 - 3.0) - 1.0, 0.0, 1.0);
    } else if (u_mode == MODE_TILES) {
        float n = texelFetch(u_source, px / 16, 0).r;
        c = n > 0.0 ? heat(n / (4.0 * u_heat_max)) : vec3(0.0);
        if (any(equal(px % 16, ivec2(0)))) c *= 0.6;  // tile borders
    } else if (u_mode == MODE_GREY) {
        float v = texture(u_source, uv).r;
        c = bg ? vec3(0.0) : vec3(clamp(v, 0.0, 1.0));  // linear values as grey, as AO buffers are shown
    } else if (u_mode == MODE_LAYER_DEPTH) {
        // A second depth layer: its depth shaded as the depth view does, black where it has none.
        float d = texelFetch(u_source, px, 0).r;
        float shade = u_far > 1e29 ? 1.0 - u_near / d : (d - u_near) / (u_far - u_near);
        c = d > 0.0 ? vec3(clamp(shade, 0.0, 1.0)) : vec3(0.0);
    } else if (u_mode == MODE_AO_ERROR) {
        // Signed: red where screen-space AO is lighter (misses occlusion), blue where darker.
        float e = clamp((texture(u_source2, uv).r - texture(u_source, uv).r) / u_error_range, -1.0, 1.0);
        c = bg ? vec3(0.0) : (e > 0.0 ? mix(vec3(1.0), vec3(0.85, 0.1, 0.1), e) : mix(vec3(1.0), vec3(0.1, 0.25, 0.9), -e));
    }
    out_color = vec4(c, 1.0);
}
