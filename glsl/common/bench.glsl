// What the benchmark kernels (glsl/bench_*.comp, `luch bench --suite kernels`) share: their
// pseudo-random choice of triangles and boxes, and the bench data the host builds for them.
#ifndef LUCH_BENCH_GLSL
#define LUCH_BENCH_GLSL

#include "bindings.glsl"

// Wang's integer hash (T. Wang, "Integer Hash Function", 1997); src/bench/kernel_data.rs has
// its twin. Ray i's k-th pick is h % n with h = bench_hash(h + k), h starting at i.
uint bench_hash(uint x) {
    x = (x ^ 61u) ^ (x >> 16);
    x *= 9u;
    x ^= x >> 4;
    x *= 0x27d4eb2du;
    x ^= x >> 15;
    return x;
}

// The bench data (src/bench/kernel_data.rs, bench_data): three arrays one after another — boxes
// (BENCH_BOX_VEC4S vec4 each: min, max), box 0 the bounds of the scene's first mesh and box
// 1 + t those of its triangle t; then for each of its T triangles (T comes in pc.pixel_count)
// its vertices (BENCH_TRIANGLE_VEC4S vec4, xyz, w = 1); then the rows of each one's Woop
// transform (BENCH_TRIANGLE_VEC4S vec4). The descriptor layout has no binding to spare, so the
// data lies in the shadow queue, which none of the rungs that read it uses otherwise
// (Renderer::write_probe_data).
layout(std430, set = 0, binding = BINDING_SHADOW_RAYS) readonly buffer BenchDataBlock { vec4 bench_data[]; };

uint bench_box(uint box) {
    return BENCH_BOX_VEC4S * box;
}

uint bench_triplet(uint triangles, uint triangle) {
    return BENCH_BOX_VEC4S * (triangles + 1u) + BENCH_TRIANGLE_VEC4S * triangle;
}

uint bench_woop(uint triangles, uint triangle) {
    return BENCH_BOX_VEC4S * (triangles + 1u) + BENCH_TRIANGLE_VEC4S * (triangles + triangle);
}

// The hit record every rung writes for ray i.
void bench_hit(uint i, float t, uint object, uint primitive, vec2 uv) {
    HitItem hit;
    hit.t = t;
    hit.object = object;
    hit.primitive = primitive;
    hit.u = uv.x;
    hit.v = uv.y;
    hit.pad0 = 0u;
    hits[i] = hit;
}

#endif
