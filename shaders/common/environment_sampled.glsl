// Still frames: the environment's specular light by GGX importance sampling of the environment
// itself, a few samples per frame (u_env_samples), a new set each frame of the still image, so
// that the refined picture converges to the Monte Carlo integral (viewer/reference/ibl.py's)
// instead of the split sum's N = V = R approximation. Frame k draws points k x u_env_samples on
// of the R2 sequence, rotated per pixel: whatever the number of frames so far, the samples drawn
// are evenly spread over the lobe. (The still image's first frame keeps the split sum: it is
// the moving frame's picture, and weighs 1/N of the still image.)
// Filtered importance sampling (Krivanek and Colbert 2007) as in shaders/ibl_prefilter.comp:
// each sample reads the source mip whose texels match its share of the lobe (for the whole
// still image's sample count), so a bright texel does not turn into fireflies.
// Needs common/brdf.glsl, common/equirect.glsl, common/sequences.glsl and environment.glsl's uniforms.

#ifdef ENV_SAMPLED
uniform sampler2D u_env_source;    // the equirectangular environment with its solid-angle mips
uniform float u_env_source_texels; // width x height of its level 0
uniform int u_sample_index;        // this frame's index in the still image
uniform int u_sample_count;        // frames the still image takes
uniform int u_env_samples;         // samples per frame

// Single-scattering specular towards V: the mean over this frame's samples of
// F(v.h) D G n.l / (4 n.v n.l pdf) L_env, pdf = D n.h / (4 v.h) (the D cancels).
vec3 sampled_specular(vec3 N, vec3 V, float rough, vec3 f0) {
    float a = rough * rough;
    float a2 = a * a;
    float n_dot_v = clamp(dot(N, V), 1e-4, 1.0);
    vec3 up = abs(N.y) < 0.999 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 T = normalize(cross(up, N));
    vec3 B = cross(N, T);
    uint total = uint(max(u_sample_count * u_env_samples, 1));
    vec2 shift = pixel_rotation(ivec2(gl_FragCoord.xy));
    float texel_solid_angle = 2.0 * EQ_PI * EQ_PI / u_env_source_texels;
    vec3 sum = vec3(0.0);
    for (int j = 0; j < u_env_samples; ++j) {
        vec2 xi = fract(r2_point(uint(u_sample_index * u_env_samples + j)) + shift);
        float cos_h = sqrt((1.0 - xi.x) / (1.0 + (a2 - 1.0) * xi.x));
        float sin_h = sqrt(max(1.0 - cos_h * cos_h, 0.0));
        float phi = 2.0 * EQ_PI * xi.y;
        vec3 H = T * (sin_h * cos(phi)) + B * (sin_h * sin(phi)) + N * cos_h;
        float v_dot_h = dot(V, H);
        vec3 L = 2.0 * v_dot_h * H - V;
        float n_dot_l = dot(N, L);
        float ok = step(0.0, n_dot_l) * step(0.0, v_dot_h);  // below the horizon: no light
        n_dot_l = max(n_dot_l, 0.0);
        v_dot_h = clamp(v_dot_h, 0.0, 1.0);
        float gv = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
        float gl = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
        float weight = ok * 0.5 / max(gv + gl, 1e-30) * 4.0 * n_dot_l * v_dot_h / max(cos_h, 1e-30);
        vec3 fresnel = f0 + (1.0 - f0) * pow(1.0 - v_dot_h, 5.0);
        float d = cos_h * cos_h * (a2 - 1.0) + 1.0;
        float pdf = a2 / (EQ_PI * d * d) * cos_h / (4.0 * max(v_dot_h, 1e-4));
        float lod = max(0.5 * log2(1.0 / (float(total) * pdf + 1e-30) / texel_solid_angle) + 1.0, 0.0);
#ifdef ENV_ROTATED
        L = u_env_rotation * L;
#endif
        sum += fresnel * weight * textureLod(u_env_source, equirect_uv(L), lod).rgb;
    }
    return sum * (u_env_scale / float(max(u_env_samples, 1)));
}
#endif
