// The material extensions' G-buffer targets, encoded by the G-buffer pass and decoded by the
// lighting passes (needs common/brdf.glsl's Surface, common/color.glsl and common/gbuffer.glsl).
// The layout and why: viewer/render/gbuffer.py.

vec4 encode_specular(Surface s) {
    return vec4(sqrt(clamp(s.specular_f0, 0.0, 1.0)), clamp(s.specular_f90, 0.0, 1.0));
}

void decode_specular(vec4 e, inout Surface s) {
    s.specular_f0 = e.rgb * e.rgb;
    s.specular_f90 = e.a;
}

const float MAX_FILM_NM = 2000.0;  // iridescence thickness: 12 bits over 0..2000 nm

uint quantise(float v, uint bits) {
    float top = float((1u << bits) - 1u);
    return uint(clamp(v, 0.0, 1.0) * top + 0.5);
}

float dequantise(uint q, uint bits) {
    return float(q) / float((1u << bits) - 1u);
}

// A tangent basis made from a unit normal alone (Duff et al. 2017), for the anisotropy's
// direction as an angle in it. The G-buffer pass builds it from the normal as the lighting passes
// will decode it (RG16 unorm rounds to nearest), so that both get the same basis.
void normal_basis(vec3 n, out vec3 t1, out vec3 t2) {
    float sgn = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (sgn + n.z);
    float b = n.x * n.y * a;
    t1 = vec3(1.0 + sgn * n.x * n.x * a, sgn * b, -sgn * n.x);
    t2 = vec3(b, sgn + n.y * n.y * a, -n.y);
}

vec3 as_stored_normal(vec3 n) {
    return decode_normal(floor(encode_normal(n) * 65535.0 + 0.5) / 65535.0);
}

// w0: coat factor | sqrt(coat roughness) | sheen roughness | anisotropy strength (8 bits each)
// w1: coat normal, octahedral (16 + 16, as the base normal)
// w2: sheen colour, sRGB (8 + 8 + 8) | iridescence factor (8)
// w3: film thickness (12) | anisotropy direction, its angle in normal_basis modulo pi (the lobe
//     is the same both ways) (10) | film ior over 1..3 (10)
uvec4 encode_layers(Surface s) {
    vec2 coat = encode_normal(s.clearcoat_normal);
    vec3 sheen = srgb_encode(s.sheen_color);
    vec3 t1, t2;
    normal_basis(as_stored_normal(s.normal), t1, t2);
    float angle = atan(dot(s.anisotropy_direction, t2), dot(s.anisotropy_direction, t1));
    angle = mod(angle, PI) / PI;  // [0, 1)
    // The coat's roughness square-rooted: 8 bits then step by 0.07 % at a mirror's 0.05, not 8 %.
    uint w0 = quantise(s.clearcoat, 8u) | (quantise(sqrt(s.clearcoat_roughness), 8u) << 8) | (quantise(s.sheen_roughness, 8u) << 16)
            | (quantise(s.anisotropy, 8u) << 24);
    uint w1 = quantise(coat.x, 16u) | (quantise(coat.y, 16u) << 16);
    uint w2 = quantise(sheen.r, 8u) | (quantise(sheen.g, 8u) << 8) | (quantise(sheen.b, 8u) << 16) | (quantise(s.iridescence, 8u) << 24);
    uint w3 = quantise(s.iridescence_thickness / MAX_FILM_NM, 12u) | ((uint(angle * 1024.0 + 0.5) & 0x3FFu) << 12)
            | (quantise((s.iridescence_ior - 1.0) / 2.0, 10u) << 22);
    return uvec4(w0, w1, w2, w3);
}

void decode_layers(uvec4 e, inout Surface s) {
    s.clearcoat = dequantise(e.x & 0xFFu, 8u);
    s.clearcoat_roughness = dequantise((e.x >> 8) & 0xFFu, 8u);
    s.clearcoat_roughness *= s.clearcoat_roughness;
    s.sheen_roughness = dequantise((e.x >> 16) & 0xFFu, 8u);
    s.anisotropy = dequantise(e.x >> 24, 8u);
    s.clearcoat_normal = decode_normal(vec2(dequantise(e.y & 0xFFFFu, 16u), dequantise(e.y >> 16, 16u)));
    s.sheen_color = srgb_decode(vec3(dequantise(e.z & 0xFFu, 8u), dequantise((e.z >> 8) & 0xFFu, 8u),
                                     dequantise((e.z >> 16) & 0xFFu, 8u)));
    s.iridescence = dequantise(e.z >> 24, 8u);
    s.iridescence_thickness = dequantise(e.w & 0xFFFu, 12u) * MAX_FILM_NM;
    float angle = float((e.w >> 12) & 0x3FFu) / 1024.0 * PI;
    vec3 t1, t2;
    normal_basis(s.normal, t1, t2);
    s.anisotropy_direction = cos(angle) * t1 + sin(angle) * t2;
    s.iridescence_ior = 1.0 + 2.0 * dequantise(e.w >> 22, 10u);
}
