#version 430 core
// The guard band's depth (viewer/render/passes/ao_guard.py, ssao.guard_band > 0): the scene seen
// with the frame's pixel grid extended by a margin on every side, as linear view depth, for AO to
// find occluders just off screen (in the spirit of Filament's GuardBandOptions).

in vec3 v_position;  // camera-relative world (shaders/mesh.vert)

uniform vec3 u_cam_forward;

out float out_depth;

void main() {
    out_depth = max(dot(v_position, u_cam_forward), 1e-30);
}
