// The one descriptor set every kernel shares (layout built in src/vk/pipeline.rs from the
// BINDING_* constants). Two descriptor sets exist, with RAYS_IN and RAYS_OUT swapped, so ray
// queues ping-pong by binding set (bounce & 1).
#ifndef LUCH_BINDINGS_GLSL
#define LUCH_BINDINGS_GLSL

// texelFetch on a texture buffer without a sampler: a uniform texel buffer is declared as an
// image, not as a sampled image (which SPIR-V 1.6 forbids for buffers).
#extension GL_EXT_samplerless_texture_functions : require

#include "types.glsl"

#ifndef FILM_FLOAT_ATOMICS
#define FILM_FLOAT_ATOMICS 0
#endif
// AOV variants record per-pixel costs and first-hit surfaces; normal kernels have no such code.
#ifndef AOV
#define AOV 0
#endif

layout(std140, set = 0, binding = BINDING_FRAME) uniform FrameBlock { FrameParams frame; };
layout(std430, set = 0, binding = BINDING_OBJECTS) readonly buffer ObjectBlock { GpuObject stored_objects[]; };
layout(std430, set = 0, binding = BINDING_MATERIALS) readonly buffer MaterialBlock { GpuMaterial stored_materials[]; };
layout(std430, set = 0, binding = BINDING_LIGHTS) readonly buffer LightBlock { GpuLight stored_lights[]; };
layout(std430, set = 0, binding = BINDING_RAYS_IN) buffer RaysInBlock { RayItem rays_in[]; };
layout(std430, set = 0, binding = BINDING_RAYS_OUT) buffer RaysOutBlock { RayItem rays_out[]; };
layout(std430, set = 0, binding = BINDING_HITS) buffer HitBlock { HitItem hits[]; };
layout(std430, set = 0, binding = BINDING_SHADOW_RAYS) buffer ShadowBlock { ShadowRay shadow_rays[]; };
layout(std430, set = 0, binding = BINDING_COUNTERS) buffer CounterBlock { QueueCounters counters; };
layout(std430, set = 0, binding = BINDING_STATS) buffer StatsBlock { BounceStats stats[]; };
#if FILM_FLOAT_ATOMICS
layout(std430, set = 0, binding = BINDING_FILM) buffer FilmBlock { float film[]; };
#else
layout(std430, set = 0, binding = BINDING_FILM) buffer FilmBlock { uint film[]; };
#endif
layout(std430, set = 0, binding = BINDING_PIXELS) writeonly buffer PixelBlock { uint pixels[]; };

layout(std430, set = 0, binding = BINDING_PLANES) readonly buffer PlaneBlock { uint planes[]; };
layout(std430, set = 0, binding = BINDING_MESHES) readonly buffer MeshBlock { GpuMesh stored_meshes[]; };
layout(std430, set = 0, binding = BINDING_INSTANCES) readonly buffer InstanceBlock { GpuInstance stored_instances[]; };
layout(std430, set = 0, binding = BINDING_AOV) buffer AovBlock { AovPixel aov[]; };
// The tile's accumulation over passes: (Σ w·L, Σ w) per pixel, and the AOVs summed over passes.
layout(std430, set = 0, binding = BINDING_ACCUM) buffer AccumBlock { vec4 accum[]; };
layout(std430, set = 0, binding = BINDING_AOV_TOTAL) buffer AovTotalBlock { AovPixel aov_total[]; };

layout(push_constant) uniform PushBlock { PushConstants pc; };

// The arrays read through a uniform texel buffer instead of their storage binding:
// GEOMETRY_ARRAY_* bits (geometry_arrays.glsl) and SCENE_ARRAY_* bits (below). llvmpipe loads a
// storage buffer lane by lane, in a loop with a bounds check and a branch per lane and per
// component, and fetches a texel for all lanes at once: texel reads are many times cheaper
// there (docs/BENCHMARKS.md "Arrays through texel buffers"). The host chooses per device.
layout(constant_id = SPEC_TEXEL_ARRAYS) const uint TEXEL_ARRAYS = 0u;

// The scene arrays as 16-byte words (R32G32B32A32_UINT texels), GPU_*_BYTES / 16 per element.
layout(set = 0, binding = BINDING_TEXEL_OBJECTS) uniform utextureBuffer texel_objects;
layout(set = 0, binding = BINDING_TEXEL_MATERIALS) uniform utextureBuffer texel_materials;
layout(set = 0, binding = BINDING_TEXEL_LIGHTS) uniform utextureBuffer texel_lights;
layout(set = 0, binding = BINDING_TEXEL_MESHES) uniform utextureBuffer texel_meshes;
layout(set = 0, binding = BINDING_TEXEL_INSTANCES) uniform utextureBuffer texel_instances;

// Word k of element i of a scene array of `bytes`-byte elements, as floats or as uints.
#define TEXEL_WORD(array, bytes, i, k) texelFetch(array, int((i) * ((bytes) / 16u) + (k)))
#define TEXEL_VEC4(array, bytes, i, k) uintBitsToFloat(TEXEL_WORD(array, bytes, i, k))

// The scene arrays, each through the binding the host chose. A texel read decodes the struct
// word by word, as laid out in types.glsl; the words a caller does not use are never fetched.
GpuObject object_at(uint i) {
    if ((TEXEL_ARRAYS & SCENE_ARRAY_OBJECTS) != 0u) {
        uvec4 w = TEXEL_WORD(texel_objects, GPU_OBJECT_BYTES, i, 4u);
        return GpuObject(TEXEL_VEC4(texel_objects, GPU_OBJECT_BYTES, i, 0u),
                         TEXEL_VEC4(texel_objects, GPU_OBJECT_BYTES, i, 1u),
                         TEXEL_VEC4(texel_objects, GPU_OBJECT_BYTES, i, 2u),
                         TEXEL_VEC4(texel_objects, GPU_OBJECT_BYTES, i, 3u), w.x, w.y, w.z, w.w);
    }
    return stored_objects[i];
}
GpuMaterial material_at(uint i) {
    if ((TEXEL_ARRAYS & SCENE_ARRAY_MATERIALS) != 0u) {
        return GpuMaterial(TEXEL_VEC4(texel_materials, GPU_MATERIAL_BYTES, i, 0u),
                           TEXEL_VEC4(texel_materials, GPU_MATERIAL_BYTES, i, 1u),
                           TEXEL_VEC4(texel_materials, GPU_MATERIAL_BYTES, i, 2u),
                           TEXEL_VEC4(texel_materials, GPU_MATERIAL_BYTES, i, 3u),
                           TEXEL_VEC4(texel_materials, GPU_MATERIAL_BYTES, i, 4u),
                           TEXEL_VEC4(texel_materials, GPU_MATERIAL_BYTES, i, 5u));
    }
    return stored_materials[i];
}
GpuLight light_at(uint i) {
    if ((TEXEL_ARRAYS & SCENE_ARRAY_LIGHTS) != 0u) {
        uvec4 w = TEXEL_WORD(texel_lights, GPU_LIGHT_BYTES, i, 5u);
        return GpuLight(TEXEL_VEC4(texel_lights, GPU_LIGHT_BYTES, i, 0u),
                        TEXEL_VEC4(texel_lights, GPU_LIGHT_BYTES, i, 1u),
                        TEXEL_VEC4(texel_lights, GPU_LIGHT_BYTES, i, 2u),
                        TEXEL_VEC4(texel_lights, GPU_LIGHT_BYTES, i, 3u),
                        TEXEL_VEC4(texel_lights, GPU_LIGHT_BYTES, i, 4u), w.x, w.y, w.z, w.w);
    }
    return stored_lights[i];
}
GpuMesh mesh_at(uint i) {
    if ((TEXEL_ARRAYS & SCENE_ARRAY_MESHES) != 0u) {
        GpuGrid grid = GpuGrid(TEXEL_VEC4(texel_meshes, GPU_MESH_BYTES, i, 0u),
                               TEXEL_VEC4(texel_meshes, GPU_MESH_BYTES, i, 1u),
                               TEXEL_VEC4(texel_meshes, GPU_MESH_BYTES, i, 2u),
                               TEXEL_WORD(texel_meshes, GPU_MESH_BYTES, i, 3u),
                               TEXEL_WORD(texel_meshes, GPU_MESH_BYTES, i, 4u));
        GpuTree tree = GpuTree(TEXEL_VEC4(texel_meshes, GPU_MESH_BYTES, i, 5u),
                               TEXEL_VEC4(texel_meshes, GPU_MESH_BYTES, i, 6u),
                               TEXEL_WORD(texel_meshes, GPU_MESH_BYTES, i, 7u));
        uvec4 w = TEXEL_WORD(texel_meshes, GPU_MESH_BYTES, i, 8u);
        uvec4 x = TEXEL_WORD(texel_meshes, GPU_MESH_BYTES, i, 9u);
        return GpuMesh(grid, tree, w.x, w.y, w.z, w.w, x.x, x.y, x.z, x.w);
    }
    return stored_meshes[i];
}
GpuInstance instance_at(uint i) {
    if ((TEXEL_ARRAYS & SCENE_ARRAY_INSTANCES) != 0u) {
        vec4 world_to_object[3] = vec4[3](TEXEL_VEC4(texel_instances, GPU_INSTANCE_BYTES, i, 0u),
                                          TEXEL_VEC4(texel_instances, GPU_INSTANCE_BYTES, i, 1u),
                                          TEXEL_VEC4(texel_instances, GPU_INSTANCE_BYTES, i, 2u));
        vec4 normal_to_world[3] = vec4[3](TEXEL_VEC4(texel_instances, GPU_INSTANCE_BYTES, i, 3u),
                                          TEXEL_VEC4(texel_instances, GPU_INSTANCE_BYTES, i, 4u),
                                          TEXEL_VEC4(texel_instances, GPU_INSTANCE_BYTES, i, 5u));
        uvec4 w = TEXEL_WORD(texel_instances, GPU_INSTANCE_BYTES, i, 6u);
        return GpuInstance(world_to_object, normal_to_world, w.x, w.y, w.z, w.w);
    }
    return stored_instances[i];
}

// The queues the ray kernels read, through texel views where TEXEL_QUEUES is set (they are
// written through their storage bindings, in an earlier dispatch).
layout(set = 0, binding = BINDING_TEXEL_RAYS_IN) uniform utextureBuffer texel_rays_in;
layout(set = 0, binding = BINDING_TEXEL_HITS) uniform utextureBuffer texel_hits;
layout(set = 0, binding = BINDING_TEXEL_SHADOW_RAYS) uniform utextureBuffer texel_shadow_rays;
// The film stages' reads of the sample film and the accumulation, likewise.
layout(set = 0, binding = BINDING_TEXEL_FILM) uniform utextureBuffer texel_film;
layout(set = 0, binding = BINDING_TEXEL_ACCUM) uniform textureBuffer texel_accum;

RayItem ray_in(uint i) {
    if ((TEXEL_ARRAYS & TEXEL_QUEUES) != 0u) {
        uvec4 a = texelFetch(texel_rays_in, int(3u * i));
        uvec4 b = texelFetch(texel_rays_in, int(3u * i + 1u));
        uvec4 c = texelFetch(texel_rays_in, int(3u * i + 2u));
        return RayItem(uintBitsToFloat(a.xyz), a.w, uintBitsToFloat(b.xyz), b.w, uintBitsToFloat(c.xyz),
                       uintBitsToFloat(c.w));
    }
    return rays_in[i];
}

HitItem hit_in(uint i) {
    if ((TEXEL_ARRAYS & TEXEL_QUEUES) != 0u) {
        uvec2 a = texelFetch(texel_hits, int(3u * i)).xy;
        uvec2 b = texelFetch(texel_hits, int(3u * i + 1u)).xy;
        uvec2 c = texelFetch(texel_hits, int(3u * i + 2u)).xy;
        return HitItem(uintBitsToFloat(a.x), a.y, b.x, uintBitsToFloat(b.y), uintBitsToFloat(c.x), c.y);
    }
    return hits[i];
}

ShadowRay shadow_ray_in(uint i) {
    if ((TEXEL_ARRAYS & TEXEL_QUEUES) != 0u) {
        uvec4 a = texelFetch(texel_shadow_rays, int(3u * i));
        uvec4 b = texelFetch(texel_shadow_rays, int(3u * i + 1u));
        uvec4 c = texelFetch(texel_shadow_rays, int(3u * i + 2u));
        return ShadowRay(uintBitsToFloat(a.xyz), a.w, uintBitsToFloat(b.xyz), uintBitsToFloat(b.w),
                         uintBitsToFloat(c.xyz), uintBitsToFloat(c.w));
    }
    return shadow_rays[i];
}

// Word k of the film's slot `slot` (its bits, for either film).
uint film_word(uint slot, uint k) {
    if ((TEXEL_ARRAYS & TEXEL_QUEUES) != 0u) {
        return texelFetch(texel_film, int(FILM_CHANNELS * slot + k)).x;
    }
#if FILM_FLOAT_ATOMICS
    return floatBitsToUint(film[FILM_CHANNELS * slot + k]);
#else
    return film[FILM_CHANNELS * slot + k];
#endif
}

// Tile pixel i's accumulation (Σ w·L, Σ w), before this dispatch's write.
vec4 accum_in(uint i) {
    if ((TEXEL_ARRAYS & TEXEL_QUEUES) != 0u) {
        return texelFetch(texel_accum, int(i));
    }
    return accum[i];
}

// Index of this wave's statistics for bounce `b`.
uint stats_index(uint b) { return pc.wave_slot * MAX_BOUNCES + b; }

#endif
