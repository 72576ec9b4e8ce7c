// Read a Surface back from the G-buffer at a pixel.

#include "gbuffer_samplers"
#include "common/gbuffer_features.glsl"

bool gbuffer_is_background(ivec2 px) {
    return texelFetch(gb_vdepth_tex, px, 0).r <= 0.0;
}

Surface gbuffer_surface(ivec2 px) {
    Surface s;
    vec4 albedo = texelFetch(gb_albedo_tex, px, 0);
    s.base_color = srgb_decode(albedo.rgb);
    s.occlusion = albedo.a;
    s.alpha = 1.0;
    vec2 m = texelFetch(gb_material_tex, px, 0).rg;
    s.metallic = m.r;
    s.roughness = m.g;
    s.emissive = texelFetch(gb_emissive_tex, px, 0).rgb;
    s.normal = decode_normal(texelFetch(gb_normal_tex, px, 0).rg);
    neutral_features(s);
#ifdef MAT_UNLIT
    s.lit = texelFetch(gb_emissive_tex, px, 0).a;
#endif
#ifdef MAT_DIFFUSE_TRANSMISSION
    vec4 specular = unpack_translucency(texelFetch(gb_specular_tex, px, 0), s);
#ifdef MAT_SPECULAR
    decode_specular(specular, s);
#endif
#elif defined(MAT_SPECULAR)
    decode_specular(texelFetch(gb_specular_tex, px, 0), s);
#endif
#if defined(MAT_CLEARCOAT) || defined(MAT_SHEEN) || defined(MAT_IRIDESCENCE) || defined(MAT_ANISOTROPY)
    decode_layers(texelFetch(gb_layers_tex, px, 0), s);
#endif
    return s;
}
