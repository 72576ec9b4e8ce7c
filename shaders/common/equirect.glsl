// Equirectangular environments (viewer/scene/environment.py): texel row 0 is up (+Y), u = 0.5
// looks along -Z. u = atan(d.x, -d.z) / 2 pi + 0.5, v = acos(d.y) / pi.

const float EQ_PI = 3.14159265358979;

vec2 equirect_uv(vec3 d) {
    return vec2(atan(d.x, -d.z) * (0.5 / EQ_PI) + 0.5, acos(clamp(d.y, -1.0, 1.0)) * (1.0 / EQ_PI));
}

vec3 equirect_direction(vec2 uv) {
    float phi = (uv.x - 0.5) * 2.0 * EQ_PI;
    float theta = uv.y * EQ_PI;
    return vec3(sin(theta) * sin(phi), cos(theta), -sin(theta) * cos(phi));
}
