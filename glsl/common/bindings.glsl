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
// The tile's accumulation over passes: (Σ w·L, Σ w) per pixel, and the AOVs summed over passes.
layout(std430, set = 0, binding = BINDING_ACCUM) buffer AccumBlock { vec4 accum[]; };
layout(std430, set = 0, binding = BINDING_AOV_TOTAL) buffer AovTotalBlock { AovPixel aov_total[]; };

layout(push_constant) uniform PushBlock { PushConstants pc; };

// Index of this wave's statistics for bounce `b`.
uint stats_index(uint b) { return pc.wave_slot * MAX_BOUNCES + b; }

#endif
