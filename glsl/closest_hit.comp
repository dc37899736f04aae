#version 460
// Stage: closest hit of every ray in the bounce's queue.
#include "scene.glsl"

layout(local_size_x = WORKGROUP_SIZE) in;

void main() {
    uint i = gl_GlobalInvocationID.x;
    uint current = pc.bounce & 1u;
    if (i >= counters.ray_count[current]) {
        return;
    }
    RayItem ray = rays_in[i];
    float t;
    vec2 uv;
    int object = closest_hit(ray.origin, ray.direction, 3.0e38, t, uv);
    HitItem hit;
    hit.t = object >= 0 ? t : -1.0;
    hit.object = object >= 0 ? uint(object) : 0xffffffffu;
    hit.u = uv.x;
    hit.v = uv.y;
    hits[i] = hit;
}
