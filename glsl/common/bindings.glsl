// The one descriptor set every kernel shares (layout built in src/vk/pipeline.rs from the
// BINDING_* constants). Two descriptor sets exist, with RAYS_IN and RAYS_OUT swapped, so ray
// queues ping-pong by binding set (bounce & 1).
#ifndef LUCH_BINDINGS_GLSL
#define LUCH_BINDINGS_GLSL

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

// The arrays read through a uniform buffer instead of their storage binding: GEOMETRY_ARRAY_*
// bits (geometry_arrays.glsl) and SCENE_ARRAY_* bits (below). The host sets a bit only where the
// whole array fits its uniform block. llvmpipe loads a storage buffer lane by lane, in a loop
// with a bounds check and a branch per lane and per component, and a uniform buffer in one
// unrolled gather: uniform reads are several times cheaper there (docs/BENCHMARKS.md "Small
// arrays in uniform buffers"). On a GPU divergent uniform reads may serialise, so the host
// chooses per device.
layout(constant_id = SPEC_UNIFORM_ARRAYS) const uint UNIFORM_ARRAYS = 0u;
#define UNIFORM_WORDS (UNIFORM_ARRAY_BYTES / 16)

// The scene arrays' uniform blocks (their structs are laid out alike in std140 and std430: every
// member is a vec4, an array of vec4 or four 32-bit scalars).
layout(std140, set = 0, binding = BINDING_UNIFORM_OBJECTS) uniform UniformObjectBlock { GpuObject uniform_objects[UNIFORM_ARRAY_BYTES / GPU_OBJECT_BYTES]; };
layout(std140, set = 0, binding = BINDING_UNIFORM_MATERIALS) uniform UniformMaterialBlock { GpuMaterial uniform_materials[UNIFORM_ARRAY_BYTES / GPU_MATERIAL_BYTES]; };
layout(std140, set = 0, binding = BINDING_UNIFORM_LIGHTS) uniform UniformLightBlock { GpuLight uniform_lights[UNIFORM_ARRAY_BYTES / GPU_LIGHT_BYTES]; };
layout(std140, set = 0, binding = BINDING_UNIFORM_MESHES) uniform UniformMeshBlock { GpuMesh uniform_meshes[UNIFORM_ARRAY_BYTES / GPU_MESH_BYTES]; };
layout(std140, set = 0, binding = BINDING_UNIFORM_INSTANCES) uniform UniformInstanceBlock { GpuInstance uniform_instances[UNIFORM_ARRAY_BYTES / GPU_INSTANCE_BYTES]; };

// The scene arrays, each through the binding the host chose.
GpuObject object_at(uint i) {
    if ((UNIFORM_ARRAYS & SCENE_ARRAY_OBJECTS) != 0u) {
        return uniform_objects[i];
    }
    return stored_objects[i];
}
GpuMaterial material_at(uint i) {
    if ((UNIFORM_ARRAYS & SCENE_ARRAY_MATERIALS) != 0u) {
        return uniform_materials[i];
    }
    return stored_materials[i];
}
GpuLight light_at(uint i) {
    if ((UNIFORM_ARRAYS & SCENE_ARRAY_LIGHTS) != 0u) {
        return uniform_lights[i];
    }
    return stored_lights[i];
}
GpuMesh mesh_at(uint i) {
    if ((UNIFORM_ARRAYS & SCENE_ARRAY_MESHES) != 0u) {
        return uniform_meshes[i];
    }
    return stored_meshes[i];
}
GpuInstance instance_at(uint i) {
    if ((UNIFORM_ARRAYS & SCENE_ARRAY_INSTANCES) != 0u) {
        return uniform_instances[i];
    }
    return stored_instances[i];
}

// Index of this wave's statistics for bounce `b`.
uint stats_index(uint b) { return pc.wave_slot * MAX_BOUNCES + b; }

#endif
