// What shading needs at a hit: the material and the outward geometric and shading normals.
#ifndef LUCH_SURFACE_GLSL
#define LUCH_SURFACE_GLSL

#include "queries.glsl"

struct Surface {
    uint material;
    vec3 geometric_normal;  // outward, unit
    vec3 shading_normal;    // outward, unit; interpolated vertex normals on smooth meshes
    bool closed;            // a solid (refracts), not a thin sheet: see object_is_solid
};

Surface surface_at(HitItem hit, vec3 p) {
    // Fields one by one: each storage-buffer load is a gather on SIMD implementations.
    uint kind = object_at(hit.object).kind;
    Surface s;
    s.material = object_at(hit.object).material;
    s.closed = object_is_solid(hit.object);
    if (scene_has(OBJECT_CSG) && kind == OBJECT_CSG) {
        // The leaf whose boundary was crossed: its material and its normal, flipped on a
        // subtracted child's surface.
        uint leaf = floatBitsToUint(object_at(hit.object).a.x) + (hit.primitive >> CSG_LEAF_SHIFT);
        vec3 n = object_normal(leaf, p, hit.primitive & CSG_PART_MASK);
        s.material = object_at(leaf).material;
        s.geometric_normal = (hit.primitive & CSG_FLIP) != 0u ? -n : n;
        s.shading_normal = s.geometric_normal;
        return s;
    }
    if (!scene_has(OBJECT_MESH) || kind != OBJECT_MESH) {
        s.geometric_normal = object_normal(hit.object, p, hit.primitive);
        s.shading_normal = s.geometric_normal;
        return s;
    }
    // Mesh: normals come back to world space by the inverse transpose of the instance transform.
    GpuInstance inst = instance_at(object_at(hit.object).instance);
    GpuMesh m = mesh_at(inst.mesh);
    uvec4 idx = mesh_triangle(m, hit.primitive);
    vec3 v0 = mesh_vertex(m, idx.x);
    vec3 face = cross(mesh_vertex(m, idx.y) - v0, mesh_vertex(m, idx.z) - v0);
    s.geometric_normal = transform_normal_at(inst, face);
    s.shading_normal = s.geometric_normal;
    if (m.has_normals != 0u) {
        vec3 n = (1.0 - hit.u - hit.v) * geometry_normal(m.vertex_base + idx.x).xyz
               + hit.u * geometry_normal(m.vertex_base + idx.y).xyz
               + hit.v * geometry_normal(m.vertex_base + idx.z).xyz;
        if (dot(n, n) > 0.0) {
            s.shading_normal = transform_normal_at(inst, n);
            // Keep the interpolated normal on the geometric normal's side.
            if (dot(s.shading_normal, s.geometric_normal) < 0.0) {
                s.shading_normal = -s.shading_normal;
            }
        }
    }
    s.material = mesh_material(inst, m, hit.primitive, s.material);
    return s;
}

#endif
