// Surface crossings of a line: what every shape unit (shapes/<kind>.glsl) returns and what the
// queries (queries.glsl) consume. src/shape/mod.rs describes the same on the CPU.
#ifndef LUCH_CROSSINGS_GLSL
#define LUCH_CROSSINGS_GLSL

#include "types.glsl"

// Up to four crossings of the whole line o + t·d (t of any sign) with one surface, in
// increasing t, each with the part of the surface it crosses (a box face, a cylinder cap). For
// a solid, consecutive crossings pair up into the intervals where the line is inside.
struct Crossings {
    vec4 t;
    uvec4 part;
    uint count;
    vec2 uv;  // triangles: barycentrics of the vertices v1 and v2 at the crossing
};

Crossings crossings_none() {
    Crossings c;
    c.t = vec4(T_INFINITY);
    c.part = uvec4(0u);
    c.count = 0u;
    c.uv = vec2(0.0);
    return c;
}

// Appends a crossing (each unit pushes its crossings in increasing t).
void crossings_push(inout Crossings c, float t, uint part) {
    // Component selects instead of c.t[c.count]: a per-invocation index into a vector is slow
    // on SIMD implementations.
    bvec4 slot = equal(uvec4(c.count), uvec4(0u, 1u, 2u, 3u));
    c.t = mix(c.t, vec4(t), slot);
    c.part = mix(c.part, uvec4(part), slot);
    c.count = min(c.count + 1u, 4u);
}

// Component i of v, and v with component i set to x (i < 4): lists of up to four values kept
// per invocation live in vectors, not arrays, since a per-invocation index into a private
// array is scratch memory that SIMD implementations read and write lane by lane.
float lane_at(vec4 v, uint i) {
    return i == 0u ? v.x : (i == 1u ? v.y : (i == 2u ? v.z : v.w));
}

vec4 lane_with(vec4 v, uint i, float x) {
    return mix(v, vec4(x), equal(uvec4(i), uvec4(0u, 1u, 2u, 3u)));
}

// n / |n|, or `fallback` where n is 0 (a cone's apex, a quadric's singular point), so that
// shading never sees a NaN normal.
vec3 unit_or(vec3 n, vec3 fallback) {
    float len2 = dot(n, n);
    return len2 > 0.0 ? n * inversesqrt(len2) : fallback;
}

// The first crossing with lo < t < hi; written out slot by slot for the same reason as
// crossings_push.
bool crossings_first(Crossings c, float lo, float hi, out float t, out uint part) {
    t = -1.0;
    part = 0u;
    if (c.count > 0u && c.t.x > lo && c.t.x < hi) {
        t = c.t.x;
        part = c.part.x;
        return true;
    }
    if (c.count > 1u && c.t.y > lo && c.t.y < hi) {
        t = c.t.y;
        part = c.part.y;
        return true;
    }
    if (c.count > 2u && c.t.z > lo && c.t.z < hi) {
        t = c.t.z;
        part = c.part.z;
        return true;
    }
    if (c.count > 3u && c.t.w > lo && c.t.w < hi) {
        t = c.t.w;
        part = c.part.w;
        return true;
    }
    return false;
}

// How many crossings lie in (lo, hi) and in [entry, exit).
uint crossings_count(Crossings c, float lo, float hi, float entry, float exit) {
    bvec4 used = lessThan(uvec4(0u, 1u, 2u, 3u), uvec4(c.count));
    bvec4 inside = bvec4(uvec4(greaterThan(c.t, vec4(lo))) * uvec4(lessThan(c.t, vec4(hi))) *
                         uvec4(greaterThanEqual(c.t, vec4(entry))) * uvec4(lessThan(c.t, vec4(exit))) *
                         uvec4(used));
    uvec4 n = uvec4(inside);
    return n.x + n.y + n.z + n.w;
}

#endif
