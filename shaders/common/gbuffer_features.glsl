// The material extensions' G-buffer targets, encoded by the G-buffer pass and decoded by the
// lighting passes (needs common/brdf.glsl's Surface, common/color.glsl and common/gbuffer.glsl).
// The layout and why: viewer/render/gbuffer.py.

// F0 square-rooted; F90 over 0..254 of the alpha's 8 bits, its top code 255 marking the
// specular-glossiness workflow (F90 = 1 and the diffuse weighted per channel).
const float SPECULAR_F90_TOP = 254.0 / 255.0;

vec4 encode_specular(Surface s) {
    float f90 = s.diffuse_per_channel > 0.5 ? 1.0 : clamp(s.specular_f90, 0.0, 1.0) * SPECULAR_F90_TOP;
    return vec4(sqrt(clamp(s.specular_f0, 0.0, 1.0)), f90);
}

void decode_specular(vec4 e, inout Surface s) {
    s.specular_f0 = e.rgb * e.rgb;
    s.diffuse_per_channel = e.a > 254.5 / 255.0 ? 1.0 : 0.0;
    s.specular_f90 = min(e.a / SPECULAR_F90_TOP, 1.0);
}

// Diffuse transmission shares the specular target, widened to 16 bits a channel: the specular's
// 8-bit code in the high byte (the same code an RGBA8 target would hold), the translucency's in
// the low byte (its colour square-rooted, its factor in alpha).
vec4 pack_translucency(vec4 specular, Surface s) {
    vec4 high = floor(clamp(specular, 0.0, 1.0) * 255.0 + 0.5);
    vec4 low = floor(clamp(vec4(sqrt(s.diffuse_transmission_color), s.diffuse_transmission), 0.0, 1.0) * 255.0 + 0.5);
    return (high * 256.0 + low) / 65535.0;
}

vec4 unpack_translucency(vec4 e, inout Surface s) {
    vec4 code = floor(e * 65535.0 + 0.5);
    vec4 high = floor(code / 256.0);
    vec4 low = (code - high * 256.0) / 255.0;
    s.diffuse_transmission_color = low.rgb * low.rgb;
    s.diffuse_transmission = low.a;
    return high / 255.0;  // the specular's code, as decode_specular reads it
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
// w2: sheen colour, square-rooted (8 + 8 + 8) | iridescence factor (8)
// w3: film thickness (12) | anisotropy direction, its angle in normal_basis modulo pi (the lobe
//     is the same both ways) (10) | film ior over 1..3 (10)
// Each feature's fields are encoded and decoded only where it is compiled in (MAT_*): a scene
// with a clearcoat alone pays for neither the anisotropy's angle nor the sheen's colour.
uvec4 encode_layers(Surface s) {
    uvec4 w = uvec4(0u);
#ifdef MAT_CLEARCOAT
    // The coat's roughness square-rooted: 8 bits then step by 0.07 % at a mirror's 0.05, not 8 %.
    vec2 coat = encode_normal(s.clearcoat_normal);
    w.x |= quantise(s.clearcoat, 8u) | (quantise(sqrt(s.clearcoat_roughness), 8u) << 8);
    w.y = quantise(coat.x, 16u) | (quantise(coat.y, 16u) << 16);
#endif
#ifdef MAT_SHEEN
    // sqrt, not sRGB: as even in 8 bits, and decoded by a multiply where sRGB costs three pow().
    vec3 sheen = sqrt(clamp(s.sheen_color, 0.0, 1.0));
    w.x |= quantise(s.sheen_roughness, 8u) << 16;
    w.z |= quantise(sheen.r, 8u) | (quantise(sheen.g, 8u) << 8) | (quantise(sheen.b, 8u) << 16);
#endif
#ifdef MAT_ANISOTROPY
    vec3 t1, t2;
    normal_basis(as_stored_normal(s.normal), t1, t2);
    float angle = atan(dot(s.anisotropy_direction, t2), dot(s.anisotropy_direction, t1));
    angle = mod(angle, PI) / PI;  // [0, 1)
    w.x |= quantise(s.anisotropy, 8u) << 24;
    w.w |= (uint(angle * 1024.0 + 0.5) & 0x3FFu) << 12;
#endif
#ifdef MAT_IRIDESCENCE
    w.z |= quantise(s.iridescence, 8u) << 24;
    w.w |= quantise(s.iridescence_thickness / MAX_FILM_NM, 12u) | (quantise((s.iridescence_ior - 1.0) / 2.0, 10u) << 22);
#endif
    return w;
}

void decode_layers(uvec4 e, inout Surface s) {
#ifdef MAT_CLEARCOAT
    s.clearcoat = dequantise(e.x & 0xFFu, 8u);
    s.clearcoat_roughness = dequantise((e.x >> 8) & 0xFFu, 8u);
    s.clearcoat_roughness *= s.clearcoat_roughness;
    s.clearcoat_normal = decode_normal(vec2(dequantise(e.y & 0xFFFFu, 16u), dequantise(e.y >> 16, 16u)));
#endif
#ifdef MAT_SHEEN
    s.sheen_roughness = dequantise((e.x >> 16) & 0xFFu, 8u);
    vec3 sheen = vec3(dequantise(e.z & 0xFFu, 8u), dequantise((e.z >> 8) & 0xFFu, 8u), dequantise((e.z >> 16) & 0xFFu, 8u));
    s.sheen_color = sheen * sheen;
#endif
#ifdef MAT_ANISOTROPY
    s.anisotropy = dequantise(e.x >> 24, 8u);
    float angle = float((e.w >> 12) & 0x3FFu) / 1024.0 * PI;
    vec3 t1, t2;
    normal_basis(s.normal, t1, t2);
    s.anisotropy_direction = cos(angle) * t1 + sin(angle) * t2;
#endif
#ifdef MAT_IRIDESCENCE
    s.iridescence = dequantise(e.z >> 24, 8u);
    s.iridescence_thickness = dequantise(e.w & 0xFFFu, 12u) * MAX_FILM_NM;
    s.iridescence_ior = 1.0 + 2.0 * dequantise(e.w >> 22, 10u);
#endif
}
