// glTF metallic-roughness material: factors times textures, normal mapping and alpha.
// Shared by the G-buffer pass and the forward pass, so that both see the same surface. Each
// texture read is compiled in only where the material has the texture (HAS_<SLOT>_TEX, set by
// viewer/render/gpu_scene.py): a texture-less slot is its factor alone.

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

// Per texture slot (0 base colour, 1 metallic-roughness, 2 normal, 3 occlusion, 4 emissive):
// the UV set it reads (glTF texCoord) and its KHR_texture_transform, identity when absent.
uniform int u_uv_set[5];
uniform mat3 u_uv_transform[5];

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

Surface sample_material() {
    Surface s;
#ifdef HAS_BASE_COLOR_TEX
    vec4 base = u_base_color * VERTEX_COLOR * texture(u_base_color_tex, slot_uv(0));
#else
    vec4 base = u_base_color * VERTEX_COLOR;
#endif
    s.base_color = base.rgb;
    s.alpha = base.a;
#ifdef HAS_MR_TEX
    vec4 mr = texture(u_mr_tex, slot_uv(1));
    s.roughness = clamp(u_roughness * mr.g, 0.0, 1.0);
    s.metallic = clamp(u_metallic * mr.b, 0.0, 1.0);
#else
    s.roughness = clamp(u_roughness, 0.0, 1.0);
    s.metallic = clamp(u_metallic, 0.0, 1.0);
#endif
#ifdef HAS_OCCLUSION_TEX
    s.occlusion = 1.0 + u_occlusion_strength * (texture(u_occlusion_tex, slot_uv(3)).r - 1.0);
#else
    s.occlusion = 1.0;
#endif
#ifdef HAS_EMISSIVE_TEX
    s.emissive = u_emissive * texture(u_emissive_tex, slot_uv(4)).rgb;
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
#ifdef HAS_NORMAL_TEX
    vec3 tn = texture(u_normal_tex, slot_uv(2)).xyz * 2.0 - 1.0;
    tn.xy *= u_normal_scale;
    vec3 n = T * tn.x + B * tn.y + N * tn.z;
    N = dot(n, n) > 1e-20 ? normalize(n) : N;
#endif
    // Non-finite input (a NaN normal that slipped through) must not reach the lighting.
    if (any(isnan(N)) || any(isinf(N))) N = vec3(0.0, 1.0, 0.0);
    s.normal = N;
    return s;
}

// Alpha MASK discards below the cutoff, as glTF specifies.
bool alpha_discarded(float alpha) {
    return u_alpha_mode == 1 && alpha < u_alpha_cutoff;
}
