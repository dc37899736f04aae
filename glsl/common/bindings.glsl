// The one descriptor set every kernel shares (layout built in src/render/pipelines.rs from the
// BINDING_* constants). Two descriptor sets exist, with RAYS_IN and RAYS_OUT swapped, so ray
// queues ping-pong by binding set (bounce & 1).
#ifndef LUCH_BINDINGS_GLSL
#define LUCH_BINDINGS_GLSL

#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require

#include "types.glsl"

#ifndef FILM_FLOAT_ATOMICS
#define FILM_FLOAT_ATOMICS 0
#endif
// AOV variants record per-pixel costs and first-hit surfaces; normal kernels have no such code.
#ifndef AOV
#define AOV 0
#endif

layout(std140, set = 0, binding = BINDING_FRAME) uniform FrameBlock { FrameParams frame; };
layout(std430, set = 0, binding = BINDING_OBJECTS) readonly buffer ObjectBlock { GpuObject objects[]; };
layout(std430, set = 0, binding = BINDING_MATERIALS) readonly buffer MaterialBlock { GpuMaterial materials[]; };
layout(std430, set = 0, binding = BINDING_LIGHTS) readonly buffer LightBlock { GpuLight lights[]; };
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
layout(std430, set = 0, binding = BINDING_MESHES) readonly buffer MeshBlock { GpuMesh meshes[]; };
layout(std430, set = 0, binding = BINDING_INSTANCES) readonly buffer InstanceBlock { GpuInstance instances[]; };
layout(std430, set = 0, binding = BINDING_AOV) buffer AovBlock { AovPixel aov[]; };

// Geometry arrays of any size are reached by device address (VK_KHR_buffer_device_address),
// which maxStorageBufferRange does not limit.
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer Vec4Array { vec4 items[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer UVec4Array { uvec4 items[]; };
layout(buffer_reference, std430, buffer_reference_align = 8) readonly buffer UVec2Array { uvec2 items[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer UintArray { uint items[]; };

// Macros, not functions or locals: glslang 11 leaves function-local buffer-reference variables
// without the AliasedPointer decoration SPIR-V requires.
#define mesh_positions() Vec4Array(frame.positions_normals_address.xy)
#define mesh_normals() Vec4Array(frame.positions_normals_address.zw)
#define mesh_triangles() UVec4Array(frame.triangles_cells_address.xy)
#define grid_cells() UVec2Array(frame.triangles_cells_address.zw)
#define grid_references() UintArray(frame.references_address.xy)

layout(push_constant) uniform PushBlock { PushConstants pc; };

// Index of this wave's statistics for bounce `b`.
uint stats_index(uint b) { return pc.wave_slot * MAX_BOUNCES + b; }

#endif
