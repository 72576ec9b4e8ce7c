// Light through a surface (KHR_materials_transmission, _volume, _dispersion), the Khronos Sample
// Viewer's screen-space approach: the transmitted light is the opaque frame's copy read where the
// refracted view ray leaves the volume (thickness along the refracted ray, in the mesh's units
// times the node's scale), at a mip level that widens with roughness and ior, attenuated by
// Beer-Lambert over that path. Thin-walled (no volume): read where the surface is, no offset.
// It takes what the specular lobes leave the diffuse (env_lobes' `left`), so that the reflected
// and the transmitted light share one Fresnel. Needs common/environment.glsl (env_lobes).

uniform sampler2D u_transmission_source;  // the opaque frame, trilinear over its mip chain
uniform float u_transmission_width;       // its width in texels
uniform mat4 u_view_proj;                 // camera-relative world -> clip (mesh.vert's)
uniform vec3 u_absorption;                // -ln(attenuation colour) / attenuation distance, per world unit
uniform float u_ior;
uniform float u_dispersion;               // 20 / the Abbe number
#ifdef VOLUME
in vec3 v_model_scale;                    // the node's scale, per axis
#endif

// The opaque frame seen through the surface at P, with the index of refraction `ior`; `path`
// is the length travelled inside the volume (world units).
vec3 transmitted_radiance(vec3 P, vec3 N, vec3 V, float roughness, float thickness, float ior, out float path) {
    vec3 exit = P;
    path = 0.0;
#ifdef VOLUME
    vec3 ray = refract(-V, N, 1.0 / ior);  // entering from air: never total internal reflection
    ray = dot(ray, ray) > 0.0 ? normalize(ray) : -V;
    vec3 travel = ray * thickness * v_model_scale;
    exit = P + travel;
    path = length(travel);
#endif
    vec4 clip = u_view_proj * vec4(exit, 1.0);
    vec2 uv = clip.w > 1e-6 ? clip.xy / clip.w * 0.5 + 0.5 : gl_FragCoord.xy / u_viewport;
    float lod = log2(u_transmission_width) * roughness * clamp(ior * 2.0 - 2.0, 0.0, 1.0);
    return textureLod(u_transmission_source, clamp(uv, 0.0, 1.0), lod).rgb;
}

vec3 transmission_light(Surface s, vec3 N, vec3 V, vec3 P) {
    float path;
#ifdef DISPERSION
    // KHR_materials_dispersion: n_F - n_C = (n_d - 1) / V, V the Abbe number = 20 / dispersion;
    // red and blue at half that spread either side of the material's ior (green).
    float half_spread = (u_ior - 1.0) * 0.025 * u_dispersion;
    vec3 through = vec3(transmitted_radiance(P, N, V, s.roughness, s.thickness, max(u_ior - half_spread, 1.0), path).r,
                        transmitted_radiance(P, N, V, s.roughness, s.thickness, u_ior, path).g,
                        transmitted_radiance(P, N, V, s.roughness, s.thickness, u_ior + half_spread, path).b);
#else
    vec3 through = transmitted_radiance(P, N, V, s.roughness, s.thickness, u_ior, path);
#endif
    through *= exp(-u_absorption * path);  // Beer-Lambert (0 absorption: no attenuation)
    vec3 light = s.base_color * (1.0 - s.metallic) * s.transmission * env_lobes(s, N, V).left * through;
#ifdef MAT_SHEEN  // what the sheen leaves below it, as for the diffuse (common/environment.glsl)
    light *= max(1.0 - max3(s.sheen_color) * s.sheen_view.y, 0.0);
#endif
#ifdef MAT_CLEARCOAT
    light *= s.coat_below;
#endif
#ifdef MAT_UNLIT
    light *= s.lit;
#endif
    return light;
}
