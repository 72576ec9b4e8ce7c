// One punctual light as the CPU packs it (viewer/render/lighting/lights.py, LightArrays.records).

struct PunctualLight {
    vec4 pos_range;     // xyz: camera-relative position, w: range
    vec4 color_type;    // rgb: colour * intensity, w: 0 point, 1 spot
    vec4 dir_scale;     // xyz: direction the light travels, w: spot angle scale
    vec4 spot_offset;   // x: spot angle offset, y: minimum distance, z: cone tangent (0: sphere volume)
};

// The smallest sphere around what a light can reach: its range sphere, or for a spot narrower
// than 45 degrees the sphere around its cone (radius r / (2 cos^2), centred that far along the
// axis). xyz: centre, w: radius. Lights are culled with it.
vec4 light_bounds(PunctualLight l) {
    float t = l.spot_offset.z;  // tan of the outer angle for cone volumes, 0 otherwise
    if (t <= 0.0 || t > 1.0) return l.pos_range;
    float r = l.pos_range.w * (1.0 + t * t) * 0.5;
    return vec4(l.pos_range.xyz + l.dir_scale.xyz * r, r);
}
