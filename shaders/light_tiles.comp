#version 430 core
// Tiled deferred shading, step 1 (Olsson and Assarsson 2011, "Tiled Shading"): bin the lights
// into 16 x 16 pixel tiles. Each work group finds its tile's depth bounds from the G-buffer,
// builds the tile's frustum (four side planes through the eye, near and far at those bounds)
// and tests every light's bounding sphere against it, for the near and the far half of the
// tile's depth range separately. Hits are marked in bitmasks and written out in light order, so
// that the shading sums lights in the same order every frame.
//
// OPAQUE_LISTS writes the near and far lists that tiled shading reads. TRANSPARENT_LIST writes a
// third list, for the forward-shaded transparent surfaces: from the near plane to the tile's
// farthest opaque depth (to infinity where the tile sees only sky), since a blended surface may
// lie anywhere in front of the opaque ones. TILE_IMAGE writes the count the tiles view shows.

#include "common/camera.glsl"
#include "gbuffer_samplers"
#include "common/light_record.glsl"

// 8 x 8 invocations per 16 x 16 tile, each looking at 2 x 2 pixels: a quarter of the atomics.
layout(local_size_x = 8, local_size_y = 8) in;
const uint GROUP = 64u;

const uint MAX_PER_TILE = TILE_CAPACITY;
const uint MASK_WORDS = MAX_LIGHTS / 32;

layout(std430, binding = 0) readonly buffer LightList { PunctualLight lights[]; };
#ifdef OPAQUE_LISTS
layout(std430, binding = 1) writeonly buffer TileLights { uint tile_lights[]; };
layout(std430, binding = 2) writeonly buffer TileCounts { uint tile_counts[]; };
#endif
#ifdef TRANSPARENT_LIST
layout(std430, binding = 3) writeonly buffer TransparentLights { uint transparent_lights[]; };
layout(std430, binding = 4) writeonly buffer TransparentCounts { uint transparent_counts[]; };
const uint MASKS = 3u;
#else
const uint MASKS = 2u;
#endif
#ifdef TILE_IMAGE
layout(r32f, binding = 0) uniform writeonly image2D u_tile_image;  // lights per tile, for the tiles view
#endif

uniform int u_light_count;
uniform int u_tiles_x;

shared uint s_zmin;
shared uint s_zmax;
shared uint s_near_max;
shared uint s_far_min;
shared uint s_mask[MASKS * MASK_WORDS];  // near half, far half, then transparent

bool sphere_in_range(vec3 c, float r, float z0, float z1) {
    return (-c.z + r >= z0) && (-c.z - r <= z1);
}

void main() {
    uint local = gl_LocalInvocationIndex;
    if (local == 0u) {
        s_zmin = 0x7f7fffffu;
        s_zmax = 0u;
        s_near_max = 0u;
        s_far_min = 0x7f7fffffu;
    }
    for (uint w = local; w < MASKS * MASK_WORDS; w += GROUP) s_mask[w] = 0u;
    barrier();

    ivec2 px0 = ivec2(gl_WorkGroupID.xy * 16u + gl_LocalInvocationID.xy * 2u);
    float d[4];
    float dmin = 3.4e38, dmax = 0.0;
    for (int k = 0; k < 4; ++k) {
        ivec2 px = px0 + ivec2(k & 1, k >> 1);
        d[k] = all(lessThan(px, ivec2(u_viewport))) ? texelFetch(gb_vdepth_tex, px, 0).r : 0.0;
        if (d[k] > 0.0) {
            dmin = min(dmin, d[k]);
            dmax = max(dmax, d[k]);
        }
    }
    if (dmax > 0.0) {  // positive floats order like their bit patterns
        atomicMin(s_zmin, floatBitsToUint(dmin));
        atomicMax(s_zmax, floatBitsToUint(dmax));
    }
    barrier();

    uint tile = gl_WorkGroupID.y * uint(u_tiles_x) + gl_WorkGroupID.x;
    bool covered = s_zmax != 0u;  // the same for the whole group
#ifndef TRANSPARENT_LIST
    if (!covered) {  // sky only: no lights
        if (local == 0u) {
#ifdef OPAQUE_LISTS
            tile_counts[3u * tile] = 0u;
            tile_counts[3u * tile + 1u] = 0u;
            tile_counts[3u * tile + 2u] = 0u;
#endif
#ifdef TILE_IMAGE
            imageStore(u_tile_image, ivec2(gl_WorkGroupID.xy), vec4(0.0));
#endif
        }
        return;
    }
#endif
    float zmin = covered ? uintBitsToFloat(s_zmin) : 0.0;
    float zmax = covered ? uintBitsToFloat(s_zmax) : 0.0;
    // Split the tile's depth range in two at its middle ("half-z"): a tile that holds a near
    // column and a far wall gets two short lists instead of one long one.
    float mid = 0.5 * (zmin + zmax);
    float near_local = 0.0, far_local = 3.4e38;
    for (int k = 0; k < 4; ++k) {
        if (d[k] <= 0.0) continue;
        if (d[k] < mid) near_local = max(near_local, d[k]);
        else far_local = min(far_local, d[k]);
    }
    if (near_local > 0.0) atomicMax(s_near_max, floatBitsToUint(near_local));
    if (far_local < 3.4e38) atomicMin(s_far_min, floatBitsToUint(far_local));
    barrier();
    bool has_near = s_near_max != 0u;
    float near_max = uintBitsToFloat(s_near_max);
    float far_min = uintBitsToFloat(s_far_min);

    // The tile's four side planes (n, d), facing inwards: through the eye, from the view rays at
    // the tile's corners, for a perspective camera; parallel to the view axis for an orthographic.
    vec2 lo = vec2(gl_WorkGroupID.xy * 16u);
    vec2 hi = min(lo + 16.0, u_viewport);
    vec4 planes[4];
    if (u_ortho > 0.5) {
        vec2 a = view_position(lo, 1.0).xy, b = view_position(hi, 1.0).xy;
        planes = vec4[4](vec4(1.0, 0.0, 0.0, -a.x), vec4(-1.0, 0.0, 0.0, b.x), vec4(0.0, 1.0, 0.0, -a.y), vec4(0.0, -1.0, 0.0, b.y));
    } else {
        vec3 r00 = view_position(lo, 1.0), r10 = view_position(vec2(hi.x, lo.y), 1.0);
        vec3 r01 = view_position(vec2(lo.x, hi.y), 1.0), r11 = view_position(hi, 1.0);
        vec3 centre = view_position((lo + hi) * 0.5, 1.0);
        vec3 n[4] = vec3[4](normalize(cross(r01, r00)), normalize(cross(r10, r11)), normalize(cross(r00, r10)), normalize(cross(r11, r01)));
        for (int k = 0; k < 4; ++k) planes[k] = vec4(n[k] * sign(dot(n[k], centre)), 0.0);
    }

    for (uint i = local; i < uint(u_light_count); i += GROUP) {
        vec4 b = light_bounds(lights[i]);
        vec3 c = u_view_rot * b.xyz;
        float r = b.w;
        bool inside = true;
        for (int k = 0; k < 4 && inside; ++k) inside = dot(planes[k].xyz, c) + planes[k].w >= -r;
        if (!inside) continue;
        uint bit = 1u << (i & 31u);
        if (covered && has_near && sphere_in_range(c, r, zmin, near_max)) atomicOr(s_mask[i >> 5u], bit);
        if (covered && sphere_in_range(c, r, far_min, zmax)) atomicOr(s_mask[MASK_WORDS + (i >> 5u)], bit);
#ifdef TRANSPARENT_LIST
        if (sphere_in_range(c, r, 0.0, covered ? zmax : 3.4e38)) atomicOr(s_mask[2u * MASK_WORDS + (i >> 5u)], bit);
#endif
    }
    barrier();

    uint words = (uint(u_light_count) + 31u) / 32u;
#ifdef OPAQUE_LISTS
    if (local < 2u) {  // one invocation per half writes its list in light order
        uint half_ = local;
        uint base = (2u * tile + half_) * MAX_PER_TILE;
        uint n = 0u;
        for (uint w = 0u; w < words; ++w) {
            uint bits = s_mask[half_ * MASK_WORDS + w];
            while (bits != 0u && n < MAX_PER_TILE) {
                uint b = uint(findLSB(bits));
                bits &= bits - 1u;
                tile_lights[base + n] = w * 32u + b;
                ++n;
            }
        }
        tile_counts[3u * tile + half_] = n;
        if (half_ == 0u) tile_counts[3u * tile + 2u] = floatBitsToUint(mid);
    }
#endif
#ifdef TRANSPARENT_LIST
    if (local == 2u) {
        uint base = tile * MAX_PER_TILE;
        uint n = 0u;
        for (uint w = 0u; w < words; ++w) {
            uint bits = s_mask[2u * MASK_WORDS + w];
            while (bits != 0u && n < MAX_PER_TILE) {
                uint b = uint(findLSB(bits));
                bits &= bits - 1u;
                transparent_lights[base + n] = w * 32u + b;
                ++n;
            }
        }
        transparent_counts[tile] = n;
    }
#endif
#ifdef TILE_IMAGE
    if (local == 3u) {
        uint found = 0u;
        for (uint w = 0u; w < words; ++w) found += uint(bitCount(s_mask[w] | s_mask[MASK_WORDS + w]));
        imageStore(u_tile_image, ivec2(gl_WorkGroupID.xy), vec4(float(found)));
    }
#endif
}
