#version 430 core
// The view's picture, rendered at the render size, at the output size: bilinear resampling.
// (When the two sizes are equal the present pass does not run.)

uniform sampler2D u_source;
uniform vec2 u_output_size;  // pixels of the output

out vec4 out_color;

void main() {
    out_color = vec4(texture(u_source, gl_FragCoord.xy / u_output_size).rgb, 1.0);
}
