// The one dispatch over the primitive kinds (src/shape/mod.rs's `match` is its CPU twin): every
// kind's crossings, normal and solidity, in the frame its parameters are given in, and the
// transform that takes world-space rays there. A kind is added by adding its unit under
// shapes/ and its `case` to each switch; there is no default case, and a test checks that every
// OBJECT_* code has its case in each switch.
#ifndef LUCH_SHAPES_GLSL
#define LUCH_SHAPES_GLSL

#include "bindings.glsl"
#include "shapes/box.glsl"
#include "shapes/cone.glsl"
#include "shapes/cylinder.glsl"
#include "shapes/disk.glsl"
#include "shapes/plane.glsl"
#include "shapes/quadric.glsl"
#include "shapes/sphere.glsl"
#include "shapes/torus.glsl"
#include "shapes/triangle.glsl"

// The object-space ray of a transformed object (M⁻¹; the direction is not normalised, so t is
// the same in both spaces).
void instance_ray(GpuInstance inst, vec3 o, vec3 d, out vec3 lo, out vec3 ld) {
    vec4 o4 = vec4(o, 1.0);
    vec4 d4 = vec4(d, 0.0);
    lo = vec3(dot(inst.world_to_object[0], o4), dot(inst.world_to_object[1], o4), dot(inst.world_to_object[2], o4));
    ld = vec3(dot(inst.world_to_object[0], d4), dot(inst.world_to_object[1], d4), dot(inst.world_to_object[2], d4));
}

// A normal back in world space, by (M⁻¹)ᵀ.
vec3 transform_normal(GpuInstance inst, vec3 n) {
    return normalize(vec3(dot(inst.normal_to_world[0].xyz, n), dot(inst.normal_to_world[1].xyz, n),
                          dot(inst.normal_to_world[2].xyz, n)));
}

// Crossings of an analytic object with the line o + t·d given in its parameters' frame. `wr`
// is the watertight test's set-up of the same line (lone triangles are always in world space).
Crossings object_crossings_local(GpuObject obj, vec3 o, vec3 d, WatertightRay wr) {
    Crossings c = crossings_none();
    switch (obj.kind) {
    case OBJECT_SPHERE:
        sphere_crossings(obj, o, d, c);
        break;
    case OBJECT_PLANE:
        plane_crossings(obj, o, d, c);
        break;
    case OBJECT_TRIANGLE:
        triangle_crossings(obj, o, wr, c);
        break;
    case OBJECT_MESH:
        // Meshes are walked triangle by triangle (queries.glsl), never crossed as a whole.
        break;
    case OBJECT_BOX:
        box_crossings(obj, o, d, c);
        break;
    case OBJECT_DISK:
        disk_crossings(obj, o, d, c);
        break;
    case OBJECT_CYLINDER:
        cylinder_crossings(obj, o, d, c);
        break;
    case OBJECT_CONE:
        cone_crossings(obj, o, d, c);
        break;
    case OBJECT_TORUS:
        torus_crossings(obj, o, d, c);
        break;
    case OBJECT_QUADRIC:
        quadric_crossings(obj, o, d, c);
        break;
    }
    return c;
}

// Crossings of an analytic object with the world-space line o + t·d (`wr` set up for it).
Crossings object_crossings(GpuObject obj, vec3 o, vec3 d, WatertightRay wr) {
    if (obj.instance == NO_INSTANCE) {
        return object_crossings_local(obj, o, d, wr);
    }
    vec3 lo, ld;
    instance_ray(instances[obj.instance], o, d, lo, ld);
    return object_crossings_local(obj, lo, ld, wr);
}

// The outward unit normal of part `part` at the point p, both in the parameters' frame.
vec3 object_normal_local(GpuObject obj, vec3 p, uint part) {
    vec3 n = vec3(0.0);
    switch (obj.kind) {
    case OBJECT_SPHERE:
        n = sphere_normal(obj, p);
        break;
    case OBJECT_PLANE:
        n = plane_normal(obj);
        break;
    case OBJECT_TRIANGLE:
        n = triangle_normal(obj);
        break;
    case OBJECT_MESH:
        // Mesh normals come from their triangles (surface.glsl).
        break;
    case OBJECT_BOX:
        n = box_normal(part);
        break;
    case OBJECT_DISK:
        n = disk_normal();
        break;
    case OBJECT_CYLINDER:
        n = cylinder_normal(p, part);
        break;
    case OBJECT_CONE:
        n = cone_normal(obj, p, part);
        break;
    case OBJECT_TORUS:
        n = torus_normal(obj, p);
        break;
    case OBJECT_QUADRIC:
        n = quadric_normal(obj, p);
        break;
    }
    return n;
}

// The outward unit normal, in world space, of part `part` of an analytic object at the
// world-space point p.
vec3 object_normal(GpuObject obj, vec3 p, uint part) {
    if (obj.instance == NO_INSTANCE) {
        return object_normal_local(obj, p, part);
    }
    GpuInstance inst = instances[obj.instance];
    vec3 lp, unused;
    instance_ray(inst, p, vec3(0.0), lp, unused);
    return transform_normal(inst, object_normal_local(obj, lp, part));
}

// Whether the object encloses a volume (refracts as its normal says), else a thin sheet that
// transmitted rays pass straight through.
bool object_is_solid(GpuObject obj) {
    bool solid = false;
    switch (obj.kind) {
    case OBJECT_SPHERE:
    case OBJECT_BOX:
    case OBJECT_TORUS:
    case OBJECT_QUADRIC:
    case OBJECT_MESH:
        solid = true;
        break;
    case OBJECT_CYLINDER:
        solid = obj.a.y == 0.0;
        break;
    case OBJECT_CONE:
        solid = obj.a.z == 0.0;
        break;
    case OBJECT_PLANE:
    case OBJECT_TRIANGLE:
    case OBJECT_DISK:
        solid = false;
        break;
    }
    return solid;
}

#endif
