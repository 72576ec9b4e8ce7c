#version 430 core
// One triangle that covers the screen; no vertex buffer needed. Its depth is u_fullscreen_z
// (clip space, 0 unless a depth-tested mask asks for another; viewer/render/graph/fullscreen.py).

uniform float u_fullscreen_z;

void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
    gl_Position = vec4(p * 2.0 - 1.0, u_fullscreen_z, 1.0);
}
