#version 430 core
// The second depth layer (viewer/render/passes/second_layer.py, ssao.layers = 2): of the surfaces
// behind the G-buffer's, the nearest one at least `u_separation` behind it (a deep G-buffer's
// minimum separation, Mara et al. 2016), as linear view depth. Fragments in front of that are
// discarded, and the depth test keeps the nearest of the rest. AO marches this layer too: it
// holds occluders that the first layer hides (the walls of a room seen through a door).

in vec3 v_position;  // camera-relative world (shaders/mesh.vert)

uniform sampler2D u_first;  // the G-buffer's linear view depth (0 = background)
uniform vec3 u_cam_forward;
uniform float u_separation;  // world units

out float out_depth;

void main() {
    float depth = dot(v_position, u_cam_forward);
    float first = texelFetch(u_first, ivec2(gl_FragCoord.xy), 0).r;
    if (first <= 0.0 || depth < first + u_separation) discard;
    out_depth = depth;
}
