// Octahedral mapping of unit vectors to [0,1]^2 (Cigolle et al. 2014): the G-buffer's normals,
// and the prefiltered environment, whose map puts +Y (the sky) at the centre and -Y in the
// corners, so that floors and sky reflections never sit on a seam or a pole.
#ifndef OCTAHEDRAL_GLSL
#define OCTAHEDRAL_GLSL

vec2 oct_wrap(vec2 v) {
    return (1.0 - abs(v.yx)) * vec2(v.x >= 0.0 ? 1.0 : -1.0, v.y >= 0.0 ? 1.0 : -1.0);
}

vec2 oct_encode(vec3 n) {
    n /= (abs(n.x) + abs(n.y) + abs(n.z));
    vec2 e = n.z >= 0.0 ? n.xy : oct_wrap(n.xy);
    return e * 0.5 + 0.5;
}

vec3 oct_decode(vec2 e) {
    vec2 f = e * 2.0 - 1.0;
    vec3 n = vec3(f, 1.0 - abs(f.x) - abs(f.y));
    float t = clamp(-n.z, 0.0, 1.0);
    n.x += n.x >= 0.0 ? -t : t;
    n.y += n.y >= 0.0 ? -t : t;
    return normalize(n);
}

// The environment's octahedral map: world (x, y, z) as octahedral (x, z, y).
vec2 env_oct_uv(vec3 d) {
    return oct_encode(d.xzy);
}

vec3 env_oct_direction(vec2 uv) {
    return oct_decode(uv).xzy;
}

#endif
