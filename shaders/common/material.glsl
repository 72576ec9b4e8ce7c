// glTF metallic-roughness material: factors times textures, normal mapping and alpha, and the
// material extensions (their factors and textures where the scene uses them: MAT_* defines from
// the frame plan; SPEC_GLOSS and UNLIT per material). Shared by the G-buffer pass and the forward
// and transparent passes, so that all see the same surface. Each texture read is compiled in only
// where the material has the texture (HAS_<SLOT>_TEX, set by viewer/render/gpu/gpu_scene.py): a
// texture-less slot is its factor alone.

uniform vec4 u_base_color;
uniform float u_metallic;
uniform float u_roughness;
uniform vec3 u_emissive;           // factor * emissive strength
uniform float u_normal_scale;
uniform float u_occlusion_strength;
uniform float u_alpha_cutoff;
uniform int u_alpha_mode;          // 0 opaque, 1 mask, 2 blend
uniform bool u_double_sided;

uniform sampler2D u_base_color_tex;   // sRGB texture: decoded by the sampler
uniform sampler2D u_mr_tex;           // g: roughness, b: metallic
uniform sampler2D u_normal_tex;
uniform sampler2D u_occlusion_tex;    // r
uniform sampler2D u_emissive_tex;     // sRGB

// The material extensions' factors (neutral for a material without them) and textures; the
// slots are viewer/scene/material_features.py's FEATURE_SLOTS, numbered on from 5.
uniform vec3 u_specular_color;        // KHR_materials_specular colour x F0 of the ior
uniform float u_specular_factor;
uniform float u_clearcoat;
uniform float u_clearcoat_roughness;
uniform float u_clearcoat_normal_scale;
uniform vec3 u_sheen_color;
uniform float u_sheen_roughness;
uniform float u_iridescence;
uniform float u_iridescence_ior;
uniform vec2 u_iridescence_thickness;  // minimum, maximum (nm)
uniform float u_anisotropy;
uniform vec2 u_anisotropy_rotation;    // cos, sin of the rotation in the tangent plane
uniform vec3 u_sg_specular;           // KHR_materials_pbrSpecularGlossiness
uniform float u_sg_glossiness;
uniform float u_transmission;         // KHR_materials_transmission
uniform float u_thickness;            // KHR_materials_volume, mesh units
uniform float u_diffuse_transmission;  // KHR_materials_diffuse_transmission
uniform vec3 u_diffuse_transmission_color;
uniform sampler2D u_clearcoat_tex;            // 5: r
uniform sampler2D u_clearcoat_roughness_tex;  // 6: g
uniform sampler2D u_clearcoat_normal_tex;     // 7
uniform sampler2D u_sheen_color_tex;          // 8: rgb, sRGB
uniform sampler2D u_sheen_roughness_tex;      // 9: a
uniform sampler2D u_specular_tex;             // 10: a
uniform sampler2D u_specular_color_tex;       // 11: rgb, sRGB
uniform sampler2D u_iridescence_tex;          // 12: r
uniform sampler2D u_iridescence_thickness_tex;  // 13: g
uniform sampler2D u_anisotropy_tex;           // 14: rg direction, b strength
uniform sampler2D u_specular_glossiness_tex;  // 15: rgb specular (sRGB), a glossiness
uniform sampler2D u_transmission_tex;         // 16: r
uniform sampler2D u_thickness_tex;            // 17: g
uniform sampler2D u_diffuse_transmission_tex;  // 18: a
uniform sampler2D u_diffuse_transmission_color_tex;  // 19: rgb, sRGB

// Per texture slot (0 base colour, 1 metallic-roughness, 2 normal, 3 occlusion, 4 emissive,
// then the extensions' as above): the UV set it reads (glTF texCoord) and its
// KHR_texture_transform, identity when absent.
uniform int u_uv_set[20];
uniform mat3 u_uv_transform[20];
// A material texture of a slot. Still frames being refined (LOD_BIAS) sample textures a little
// sharper with each frame (a negative LOD bias, -1/2 log2 of the frames so far, down to the still
// image's frame count): N frames are N samples a pixel, whose average stands for the texture at
// sqrt(N) times the resolution, as the supersampled reference samples it. Other frames compile
// without the bias: an explicit one is not free on software GL.
#ifdef LOD_BIAS
uniform float u_lod_bias;
#define material_texture(tex, slot) texture(tex, slot_uv(slot), u_lod_bias)
#else
#define material_texture(tex, slot) texture(tex, slot_uv(slot))
#endif

in vec3 v_position;   // camera-relative world position
in vec3 v_normal;
in vec2 v_uv;
in vec2 v_uv1;        // TEXCOORD_1 (TEXCOORD_0 where the mesh has none)
#ifdef HAS_COLOR
in vec4 v_color;      // COLOR_0
#define VERTEX_COLOR v_color
#else
#define VERTEX_COLOR vec4(1.0)  // white, and no interpolant (llvmpipe pays per varying per triangle)
#endif
in vec4 v_tangent;

vec2 slot_uv(int slot) {
    vec2 uv = u_uv_set[slot] == 1 ? v_uv1 : v_uv;
    return (u_uv_transform[slot] * vec3(uv, 1.0)).xy;
}

// ---- the material extensions ----------------------------------------------------------------
void sample_features(inout Surface s, vec3 T, vec3 B, vec3 geometric_normal) {
#ifdef SPEC_GLOSS  // the specular-glossiness workflow: diffuse (in the base slot), specular F0, glossiness
    vec3 specular = u_sg_specular;
    float gloss = u_sg_glossiness;
#ifdef HAS_SPECULAR_GLOSSINESS_TEX
    vec4 sg = material_texture(u_specular_glossiness_tex, 15);
    specular *= sg.rgb;
    gloss *= sg.a;
#endif
#ifndef SPEC_GLOSS_WHOLE_DIFFUSE  // (materials.spec_gloss_diffuse = sample-viewer: the Khronos Sample Viewer's)
    s.base_color *= 1.0 - max(specular.r, max(specular.g, specular.b));  // the extension's c_diff
#endif
    s.metallic = 0.0;
    s.roughness = clamp(1.0 - gloss, 0.0, 1.0);
    s.specular_f0 = specular;
    s.specular_f90 = 1.0;
    s.diffuse_per_channel = 1.0;
#elif defined(MAT_SPECULAR)
    vec3 color = u_specular_color;
    float factor = u_specular_factor;
#ifdef HAS_SPECULAR_COLOR_TEX
    color *= material_texture(u_specular_color_tex, 11).rgb;
#endif
#ifdef HAS_SPECULAR_TEX
    factor *= material_texture(u_specular_tex, 10).a;
#endif
    s.specular_f0 = min(color, vec3(1.0)) * factor;
    s.specular_f90 = factor;
#endif
#ifdef MAT_CLEARCOAT
    s.clearcoat = u_clearcoat;
    s.clearcoat_roughness = u_clearcoat_roughness;
#ifdef HAS_CLEARCOAT_TEX
    s.clearcoat *= material_texture(u_clearcoat_tex, 5).r;
#endif
#ifdef HAS_CLEARCOAT_ROUGHNESS_TEX
    s.clearcoat_roughness *= material_texture(u_clearcoat_roughness_tex, 6).g;
#endif
    s.clearcoat_normal = geometric_normal;  // without its own normal map the coat is not normal-mapped
#ifdef HAS_CLEARCOAT_NORMAL_TEX
    vec3 ct = material_texture(u_clearcoat_normal_tex, 7).xyz * 2.0 - 1.0;
    ct.xy *= u_clearcoat_normal_scale;
    vec3 cn = T * ct.x + B * ct.y + geometric_normal * ct.z;
    s.clearcoat_normal = dot(cn, cn) > 1e-20 ? normalize(cn) : geometric_normal;
#endif
#endif
#ifdef MAT_SHEEN
    s.sheen_color = u_sheen_color;
    s.sheen_roughness = u_sheen_roughness;
#ifdef HAS_SHEEN_COLOR_TEX
    s.sheen_color *= material_texture(u_sheen_color_tex, 8).rgb;
#endif
#ifdef HAS_SHEEN_ROUGHNESS_TEX
    s.sheen_roughness *= material_texture(u_sheen_roughness_tex, 9).a;
#endif
#endif
#ifdef MAT_IRIDESCENCE
    s.iridescence = u_iridescence;
    s.iridescence_ior = u_iridescence_ior;
    s.iridescence_thickness = u_iridescence_thickness.y;
#ifdef HAS_IRIDESCENCE_TEX
    s.iridescence *= material_texture(u_iridescence_tex, 12).r;
#endif
#ifdef HAS_IRIDESCENCE_THICKNESS_TEX
    s.iridescence_thickness = mix(u_iridescence_thickness.x, u_iridescence_thickness.y,
                                  material_texture(u_iridescence_thickness_tex, 13).g);
#endif
#endif
#ifdef MAT_ANISOTROPY
    vec2 direction = vec2(1.0, 0.0);
    s.anisotropy = u_anisotropy;
#ifdef HAS_ANISOTROPY_TEX
    vec3 at = material_texture(u_anisotropy_tex, 14).rgb;
    direction = at.rg * 2.0 - 1.0;
    s.anisotropy *= at.b;
#endif
    vec2 r = u_anisotropy_rotation;
    direction = vec2(r.x * direction.x - r.y * direction.y, r.y * direction.x + r.x * direction.y);
    vec3 d = T * direction.x + B * direction.y;
    d -= s.normal * dot(s.normal, d);  // in the plane of the (normal-mapped) normal
    s.anisotropy_direction = dot(d, d) > 1e-20 ? normalize(d) : T;
    s.anisotropy = clamp(s.anisotropy, 0.0, 1.0);
#endif
#ifdef TRANSMISSION  // KHR_materials_transmission and _volume (common/transmission.glsl)
    s.transmission = u_transmission;
#ifdef HAS_TRANSMISSION_TEX
    s.transmission *= material_texture(u_transmission_tex, 16).r;
#endif
    s.transmission = clamp(s.transmission, 0.0, 1.0);
#ifdef VOLUME
    s.thickness = u_thickness;
#ifdef HAS_THICKNESS_TEX
    s.thickness *= material_texture(u_thickness_tex, 17).g;
#endif
    s.thickness = max(s.thickness, 0.0);
#endif
#endif
#ifdef MAT_DIFFUSE_TRANSMISSION
    s.diffuse_transmission = u_diffuse_transmission;
    s.diffuse_transmission_color = u_diffuse_transmission_color;
#ifdef HAS_DIFFUSE_TRANSMISSION_TEX
    s.diffuse_transmission *= material_texture(u_diffuse_transmission_tex, 18).a;
#endif
#ifdef HAS_DIFFUSE_TRANSMISSION_COLOR_TEX
    s.diffuse_transmission_color *= material_texture(u_diffuse_transmission_color_tex, 19).rgb;
#endif
    s.diffuse_transmission = clamp(s.diffuse_transmission, 0.0, 1.0);
    s.diffuse_transmission_color = clamp(s.diffuse_transmission_color, 0.0, 1.0);
#endif
#ifdef UNLIT  // KHR_materials_unlit: the base colour alone, no light and no emission
    s.lit = 0.0;
    s.emissive = vec3(0.0);
#endif
}

Surface sample_material() {
    Surface s;
#ifdef HAS_BASE_COLOR_TEX
    vec4 base = u_base_color * VERTEX_COLOR * material_texture(u_base_color_tex, 0);
#else
    vec4 base = u_base_color * VERTEX_COLOR;
#endif
    s.base_color = base.rgb;
    s.alpha = base.a;
#ifdef HAS_MR_TEX
    vec4 mr = material_texture(u_mr_tex, 1);
    s.roughness = clamp(u_roughness * mr.g, 0.0, 1.0);
    s.metallic = clamp(u_metallic * mr.b, 0.0, 1.0);
#else
    s.roughness = clamp(u_roughness, 0.0, 1.0);
    s.metallic = clamp(u_metallic, 0.0, 1.0);
#endif
#ifdef HAS_OCCLUSION_TEX
    s.occlusion = 1.0 + u_occlusion_strength * (material_texture(u_occlusion_tex, 3).r - 1.0);
#else
    s.occlusion = 1.0;
#endif
#ifdef HAS_EMISSIVE_TEX
    s.emissive = u_emissive * material_texture(u_emissive_tex, 4).rgb;
#else
    s.emissive = u_emissive;
#endif

#ifdef FLAT_NORMALS  // no normals in the file and the mesh deforms: the triangle's own, this frame
    vec3 N = normalize(cross(dFdx(v_position), dFdy(v_position))) * (gl_FrontFacing ? 1.0 : -1.0);
#else
    vec3 N = normalize(v_normal);
#endif
    vec3 T = v_tangent.xyz - N * dot(N, v_tangent.xyz);
    T = dot(T, T) > 1e-20 ? normalize(T) : vec3(1.0, 0.0, 0.0);
    vec3 B = cross(N, T) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
    if (u_double_sided && !gl_FrontFacing) {
        N = -N; T = -T; B = -B;
    }
    vec3 geometric_normal = N;
#ifdef HAS_NORMAL_TEX
    vec3 tn = material_texture(u_normal_tex, 2).xyz * 2.0 - 1.0;
    tn.xy *= u_normal_scale;
    vec3 n = T * tn.x + B * tn.y + N * tn.z;
    N = dot(n, n) > 1e-20 ? normalize(n) : N;
#endif
    // Non-finite input (a NaN normal that slipped through) must not reach the lighting.
    if (any(isnan(N)) || any(isinf(N))) N = vec3(0.0, 1.0, 0.0);
    s.normal = N;
    neutral_features(s);
    sample_features(s, T, B, geometric_normal);
    return s;
}

// Alpha MASK discards below the cutoff, as glTF specifies.
bool alpha_discarded(float alpha) {
    return u_alpha_mode == 1 && alpha < u_alpha_cutoff;
}
