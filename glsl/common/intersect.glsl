// Ray–primitive intersection; src/reference.rs holds the same math in f64 for the tests.
#ifndef LUCH_INTERSECT_GLSL
#define LUCH_INTERSECT_GLSL

#include "types.glsl"

// Both roots of |o + t·d - c|² = r² (t0 <= t1), or false when the ray misses.
// Uses the stable form of the quadratic (Numerical Recipes §5.6) so near-tangent and distant
// spheres keep their precision.
bool sphere_roots(vec3 o, vec3 d, vec4 sphere, out float t0, out float t1) {
    vec3 oc = o - sphere.xyz;
    float a = dot(d, d);
    float b = dot(oc, d);
    // c computed as |oc|² - r² loses precision far away; subtracting the projection on d first
    // (Hearn & Baker / Ray Tracing Gems ch. 7) keeps the discriminant accurate.
    vec3 perp = oc - (b / a) * d;
    float disc = sphere.w * sphere.w - dot(perp, perp);
    if (disc < 0.0) {
        return false;
    }
    float c = dot(oc, oc) - sphere.w * sphere.w;
    float q = -b - sign(b) * sqrt(a * disc);
    if (b == 0.0) {
        q = -sqrt(a * disc);
    }
    float r0 = c / q;
    float r1 = q / a;
    t0 = min(r0, r1);
    t1 = max(r0, r1);
    return true;
}

// Nearest root in (tmin, tmax), or -1.
float intersect_sphere(vec3 o, vec3 d, vec4 sphere, float tmin, float tmax) {
    float t0, t1;
    if (!sphere_roots(o, d, sphere, t0, t1)) {
        return -1.0;
    }
    if (t0 > tmin && t0 < tmax) {
        return t0;
    }
    if (t1 > tmin && t1 < tmax) {
        return t1;
    }
    return -1.0;
}

// Plane n·p = offset.
float intersect_plane(vec3 o, vec3 d, vec4 plane, float tmin, float tmax) {
    float denom = dot(plane.xyz, d);
    if (denom == 0.0) {
        return -1.0;
    }
    float t = (plane.w - dot(plane.xyz, o)) / denom;
    return (t > tmin && t < tmax) ? t : -1.0;
}

// Möller & Trumbore 1997, "Fast, Minimum Storage Ray/Triangle Intersection". Returns t and the
// barycentrics (u, v) of v1 and v2; t = -1 on a miss. Edges are inclusive (u, v >= 0,
// u + v <= 1), so a ray through a shared edge hits at least one of the two triangles.
float intersect_triangle(vec3 o, vec3 d, vec3 v0, vec3 v1, vec3 v2, float tmin, float tmax, out vec2 uv) {
    uv = vec2(0.0);
    vec3 e1 = v1 - v0;
    vec3 e2 = v2 - v0;
    vec3 p = cross(d, e2);
    float det = dot(e1, p);
    if (det == 0.0) {
        return -1.0;
    }
    float inv_det = 1.0 / det;
    vec3 s = o - v0;
    float u = dot(s, p) * inv_det;
    if (u < 0.0 || u > 1.0) {
        return -1.0;
    }
    vec3 q = cross(s, e1);
    float v = dot(d, q) * inv_det;
    if (v < 0.0 || u + v > 1.0) {
        return -1.0;
    }
    float t = dot(e2, q) * inv_det;
    if (t > tmin && t < tmax) {
        uv = vec2(u, v);
        return t;
    }
    return -1.0;
}

// Outward geometric normal of an object at a point on it.
vec3 object_normal(GpuObject obj, vec3 p) {
    if (obj.kind == OBJECT_SPHERE) {
        return (p - obj.a.xyz) / obj.a.w;
    }
    if (obj.kind == OBJECT_PLANE) {
        return obj.a.xyz;
    }
    return normalize(cross(obj.b.xyz - obj.a.xyz, obj.c.xyz - obj.a.xyz));
}

// Nearest hit of one object in (tmin, tmax); t = -1 on a miss.
float intersect_object(GpuObject obj, vec3 o, vec3 d, float tmin, float tmax, out vec2 uv) {
    uv = vec2(0.0);
    if (obj.kind == OBJECT_SPHERE) {
        return intersect_sphere(o, d, obj.a, tmin, tmax);
    }
    if (obj.kind == OBJECT_PLANE) {
        return intersect_plane(o, d, obj.a, tmin, tmax);
    }
    return intersect_triangle(o, d, obj.a.xyz, obj.b.xyz, obj.c.xyz, tmin, tmax, uv);
}

#endif
