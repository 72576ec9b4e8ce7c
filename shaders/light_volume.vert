#version 430 core
// Light volumes, drawn instanced: a unit sphere (points, wide spots) or a unit cone (spots)
// is placed and scaled per light from its instance record. The meshes circumscribe the unit
// sphere / cone, so a volume is an exact bound of where its light is non-zero.

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec4 in_pos_range;
layout(location = 2) in vec4 in_color_type;
layout(location = 3) in vec4 in_dir_scale;
layout(location = 4) in vec4 in_spot_offset;  // x: offset, y: min distance, z: cone tan (0 = sphere)

uniform mat4 u_view_proj;

flat out vec4 f_pos_range;
flat out vec4 f_color_type;
flat out vec4 f_dir_scale;
flat out vec4 f_spot_offset;

void main() {
    vec3 center = in_pos_range.xyz;
    float range = in_pos_range.w;
    vec3 world;
    if (in_spot_offset.z > 0.0) {
        // Cone along the light's direction, apex at the light, base at distance `range`.
        vec3 d = in_dir_scale.xyz;
        vec3 up = abs(d.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
        vec3 x = normalize(cross(up, d));
        vec3 y = cross(d, x);
        float radius = range * in_spot_offset.z;
        world = center + (x * in_position.x + y * in_position.y) * radius + d * (in_position.z * range);
    } else {
        world = center + in_position * range;
    }
    f_pos_range = in_pos_range;
    f_color_type = in_color_type;
    f_dir_scale = in_dir_scale;
    f_spot_offset = in_spot_offset;
    gl_Position = u_view_proj * vec4(world, 1.0);
}
