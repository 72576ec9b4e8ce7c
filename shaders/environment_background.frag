#version 430 core
// The environment drawn where no geometry is (lighting.environment_background): each sky pixel
// looks up its view ray, sharp from the source's mips or blurred from the GGX-prefiltered map.
// A depth-tested mask (the stored depth equal to the clear) keeps it off covered pixels.

#include "common/color.glsl"
#include "common/camera.glsl"
#include "common/equirect.glsl"
#include "common/octahedral.glsl"

uniform sampler2D u_env_source;    // the environment with its mip chain
uniform sampler2D u_env_specular;  // prefiltered by roughness
uniform mat3 u_env_rotation;       // world -> environment axes
uniform float u_lod;               // of the source: its texels per pixel, log2
uniform float u_blur_lod;          // > 0: the prefiltered map's level instead
uniform float u_env_scale;
uniform float u_hdr_clamp;

out vec4 out_color;

void main() {
    vec3 ray = u_ortho > 0.5 ? -view_direction(vec3(0.0)) : normalize(reconstruct_position(gl_FragCoord.xy, 1.0));
    vec3 d = u_env_rotation * ray;
    vec3 radiance = u_blur_lod > 0.0 ? textureLod(u_env_specular, env_oct_uv(d), u_blur_lod).rgb
                                     : textureLod(u_env_source, equirect_uv(d), u_lod).rgb;
    out_color = vec4(finite_clamp(radiance * u_env_scale, u_hdr_clamp), 1.0);
}
