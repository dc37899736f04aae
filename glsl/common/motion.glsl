// Motion blur: moving objects at the time of the query's ray (src/shape/motion.rs is the CPU
// twin). An object moving by v and θ about the unit axis a through its origin c is at time t at
// M(t)·x = R(t·θ)·(M·x − c) + c + t·v, so a world-space ray reaches it by the inverse
// displacement, p ↦ R(−t·θ)·(p − c − t·v) + c, before the instance's own M⁻¹, and normals
// come back by (M⁻¹)ᵀ, then R(t·θ). The displacement is the instance record after the
// object's (GpuInstance::motion); without moving objects (scene_moves()) it all compiles away.
#ifndef LUCH_MOTION_GLSL
#define LUCH_MOTION_GLSL

#include "bindings.glsl"
#include "random.glsl"
#include "scene_kinds.glsl"

// The time of the ray being queried: each kernel sets it before its queries and surface look-ups
// (query_time); 0 in scenes without moving objects.
float ray_time = 0.0;

// The time of the rays of sample slot `slot`: its sample's time within the shutter, or the
// shutter's opening for batch queries (Renderer::intersect, which pass no tile: tile_stride 0).
float query_time(uint slot) {
    if (!scene_moves()) {
        return 0.0;
    }
    return pc.tile_stride == 0u ? frame.shutter.x : sample_time(slot);
}

// x rotated by `angle` radians about the unit `axis` (Rodrigues' formula).
vec3 rotate_about(vec3 axis, float angle, vec3 x) {
    float s = sin(angle);
    float c = cos(angle);
    return x * c + cross(axis, x) * s + axis * (dot(axis, x) * (1.0 - c));
}

// The world-space line o + t·d moved back to where a moving object was at time 0, by motion
// record `motion` at ray_time; the direction stays unnormalised, so t is unchanged.
void motion_unmove(uint motion, inout vec3 o, inout vec3 d) {
    vec4 velocity_angle = instance_at(motion).world_to_object[0];
    vec3 origin = instance_at(motion).world_to_object[1].xyz;
    vec3 axis = instance_at(motion).world_to_object[2].xyz;
    float angle = -ray_time * velocity_angle.w;
    o = rotate_about(axis, angle, o - origin - ray_time * velocity_angle.xyz) + origin;
    d = rotate_about(axis, angle, d);
}

// A world-space direction of the object at time 0 turned to where it is at ray_time.
vec3 motion_turn(uint motion, vec3 n) {
    vec4 velocity_angle = instance_at(motion).world_to_object[0];
    vec3 axis = instance_at(motion).world_to_object[2].xyz;
    return rotate_about(axis, ray_time * velocity_angle.w, n);
}

#endif
