// The triangle, lone or of a mesh: the watertight ray–triangle test of Woop, Benthin & Wald
// 2013, "Watertight Ray/Triangle Intersection" (JCGT 2(1)). src/shape/triangle.rs is its CPU
// twin (in f64, Möller–Trumbore). A lone triangle's a, b, c are its vertices in world space.
#ifndef LUCH_SHAPE_TRIANGLE_GLSL
#define LUCH_SHAPE_TRIANGLE_GLSL

#include "crossings.glsl"

// Per-ray constants of the test: shear the ray onto +z. The axis permutation is kept as
// one-hot vectors (dot products), not indices, for SIMD speed.
struct WatertightRay {
    vec3 kx;    // one-hot: picks the permuted x axis
    vec3 ky;
    vec3 kz;    // the ray's dominant axis
    vec3 shear; // Sx, Sy, Sz
};

WatertightRay watertight_ray(vec3 d) {
    vec3 ad = abs(d);
    int kz = (ad.x >= ad.y && ad.x >= ad.z) ? 0 : (ad.y >= ad.z ? 1 : 2);
    int kx = (kz + 1) % 3;
    int ky = (kx + 1) % 3;
    float dz = kz == 0 ? d.x : (kz == 1 ? d.y : d.z);
    if (dz < 0.0) {
        int tmp = kx;
        kx = ky;
        ky = tmp;
    }
    WatertightRay r;
    r.kx = vec3(equal(ivec3(kx), ivec3(0, 1, 2)));
    r.ky = vec3(equal(ivec3(ky), ivec3(0, 1, 2)));
    r.kz = vec3(equal(ivec3(kz), ivec3(0, 1, 2)));
    r.shear = vec3(dot(d, r.kx) / dz, dot(d, r.ky) / dz, 1.0 / dz);
    return r;
}

// The crossing t and barycentrics (u, v) of v1 and v2, at any t; false on a miss. Edges shared
// by two triangles are hit by exactly one side or both, never by neither.
bool watertight_crossing(WatertightRay r, vec3 o, vec3 v0, vec3 v1, vec3 v2, out float t, out vec2 uv) {
    t = -1.0;
    uv = vec2(0.0);
    vec3 a = v0 - o;
    vec3 b = v1 - o;
    vec3 c = v2 - o;
    float az = dot(a, r.kz);
    float bz = dot(b, r.kz);
    float cz = dot(c, r.kz);
    float ax = dot(a, r.kx) - r.shear.x * az;
    float ay = dot(a, r.ky) - r.shear.y * az;
    float bx = dot(b, r.kx) - r.shear.x * bz;
    float by = dot(b, r.ky) - r.shear.y * bz;
    float cx = dot(c, r.kx) - r.shear.x * cz;
    float cy = dot(c, r.ky) - r.shear.y * cz;
    float u = cx * by - cy * bx;
    float v = ax * cy - ay * cx;
    float w = bx * ay - by * ax;
    if ((u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0)) {
        return false;
    }
    float det = u + v + w;
    if (det == 0.0) {
        return false;
    }
    t = r.shear.z * (u * az + v * bz + w * cz) / det;
    uv = vec2(v, w) / det;
    return true;
}

// t in [tmin, tmax] and the barycentrics; -1 on a miss.
float intersect_watertight(WatertightRay r, vec3 o, vec3 v0, vec3 v1, vec3 v2, float tmin, float tmax, out vec2 uv) {
    float t;
    if (!watertight_crossing(r, o, v0, v1, v2, t, uv) || !(t >= tmin && t <= tmax)) {
        uv = vec2(0.0);
        return -1.0;
    }
    return t;
}

// A lone triangle: its crossing at any t (the queries clip it to their range).
void triangle_crossings(vec3 v0, vec3 v1, vec3 v2, vec3 o, WatertightRay wr, inout Crossings c) {
    float t;
    vec2 uv;
    if (watertight_crossing(wr, o, v0, v1, v2, t, uv)) {
        crossings_push(c, t, 0u);
        c.uv = uv;
    }
}

vec3 triangle_normal(vec3 v0, vec3 v1, vec3 v2) {
    return normalize(cross(v1 - v0, v2 - v0));
}

#endif
