// The three scene queries — closest hit, occlusion and transmittance — over the two-level
// structure: planes are tested apart, a top level (grid, BVH, kd-tree or octree) holds the bounded objects
// (analytic objects and mesh instances), and each mesh has a structure of its triangles in its
// object space. Each query is written once per level over the candidates a walk yields
// (accel.glsl's Candidates, whatever the kind), and every analytic object is tested through
// the one dispatch of shapes.glsl. src/reference/mirror.rs mirrors every query step for step.
#ifndef LUCH_QUERIES_GLSL
#define LUCH_QUERIES_GLSL

#include "costs.glsl"
#include "csg.glsl"
#include "filters.glsl"
#include "accel.glsl"
#include "shapes.glsl"

// CSGs and blobs, whose crossings are swept in t order (compiled away without them).
bool is_swept(uint kind) {
    return (scene_has(OBJECT_CSG) && kind == OBJECT_CSG) || (scene_has(OBJECT_BLOB) && kind == OBJECT_BLOB);
}

// A CSG or blob already tested by a query, with its first crossing.
struct SweptObject {
    uint index;
    bool hit;
    float t;
    uint part;
};

SweptObject swept_none() {
    SweptObject s;
    s.index = 0xffffffffu;
    s.hit = false;
    s.t = 0.0;
    s.part = 0u;
    return s;
}

// Whether the queries sweep the scene's blobs through csg_sweep, each as a CSG of one leaf:
// where the scene holds CSGs, whose sweep holds the blob's code anyway, so that a query holds
// it once.
bool blobs_swept_as_csg() {
    return scene_has(OBJECT_CSG);
}

// The first crossing with lo < t < hi of CSG or blob `index` (of kind `kind`), with the part
// crossed.
bool swept_first(uint index, uint kind, vec3 o, vec3 d, WatertightRay wr, float lo, float hi, out float t,
                 out uint part) {
    t = -1.0;
    part = 0u;
    if (blobs_swept_as_csg()) {
        vec3 unused = vec3(1.0);
        return csg_sweep(index, kind, o, d, wr, lo, hi, 0.0, 0.0, true, t, part, unused);
    }
    vec3 bo, bd;
    object_line(index, OBJECT_BLOB, o, d, bo, bd);
    return blob_next(index, bo, bd, lo, hi, blob_inside(index, bo + lo * bd), t);
}

// The first crossing with lo < t < hi of analytic object `index` of a kind whose crossings are
// computed whole (not swept), with the part crossed and, for triangles, its barycentrics. The
// queries call it and swept_first apart, so that neither call holds the other's code.
bool crossed_first(uint index, uint kind, vec3 o, vec3 d, WatertightRay wr, float lo, float hi, out float t,
                   out uint part, out vec2 uv) {
    Crossings x = object_crossings(index, kind, o, d, wr);
    uv = x.uv;
    return crossings_first(x, lo, hi, t, part);
}

// Light through analytic object `index` between t in (lo, hi), counting each crossing that
// lies in [entry, exit) (a grid cell's stretch of the ray) once.
vec3 object_transmittance(uint index, uint kind, vec3 o, vec3 d, WatertightRay wr, float lo, float hi, float entry,
                          float exit) {
    vec3 transmit = vec3(1.0);
    if (is_swept(kind) && blobs_swept_as_csg()) {
        float t;
        uint part;
        // The crossings past this cell's exit count in a later cell.
        csg_sweep(index, kind, o, d, wr, lo, min(hi, exit), entry, exit, false, t, part, transmit);
        return transmit;
    }
    if (scene_has(OBJECT_BLOB) && !blobs_swept_as_csg() && kind == OBJECT_BLOB) {
        vec3 bo, bd;
        object_line(index, OBJECT_BLOB, o, d, bo, bd);
        vec3 f = crossing_filter(object_at(index).material);
        bool inside = blob_inside(index, bo + lo * bd);
        float t = lo;
        while (blob_next(index, bo, bd, t, min(hi, exit), inside, t)) {
            inside = !inside;
            if (t >= entry && t < exit) {
                transmit *= f;
                if (blocked(transmit)) {
                    break;
                }
            }
        }
        return transmit;
    }
    uint n = crossings_count(object_crossings(index, kind, o, d, wr), lo, hi, entry, exit);
    return n > 0u ? filter_power(crossing_filter(object_at(index).material), n) : transmit;
}


// The three vertices of a mesh triangle (object space) and its MTL material slot in w.
uvec4 mesh_triangle(GpuMesh m, uint triangle) {
    return geometry_triangle(m.triangle_base + triangle);
}

vec3 mesh_vertex(GpuMesh m, uint index) {
    return geometry_position(m.vertex_base + index).xyz;
}

// Where the vertex triplet of the mesh candidate at `reference` (a position in the reference
// array) starts in the position array (render::geometry's append_triplets). Where the mesh's
// kind references each triangle once, the triplets are in reference order and the position
// alone finds it; else they are in triangle order, by the triangle the reference names.
uint mesh_triplet(GpuMesh m, uint reference) {
    uint slot = accel_references_once(mesh_accel()) ? reference - m.tree.nodes.z : grid_reference(reference);
    return m.triplet_base + 3u * slot;
}

// The triangle index a triplet holds, from the w of its first two positions.
uint mesh_triplet_triangle(vec4 v0, vec4 v1) {
    return uint(v0.w) * 4096u + uint(v1.w);
}

// Tests the mesh candidate at `reference` against [tmin, min(t_best, c.exit)] for
// mesh_closest: a hit that beats the best so far becomes it (found) and shortens the walk.
// True for a hit that ends an any-hit query.
bool mesh_test(GpuMesh m, WatertightRay wr, vec3 o, float tmin, bool any_hit, uint reference, inout Candidates c,
               inout bool found, inout float t_best, inout uint triangle, inout vec2 uv_best) {
    uint at = mesh_triplet(m, reference);
    vec4 v0 = geometry_position(at);
    vec4 v1 = geometry_position(at + 1u);
    vec4 v2 = geometry_position(at + 2u);
    vec2 uv;
    COUNT_TEST(OBJECT_MESH);
    // The test's range ends at the candidate's exit: a hit beyond it is found again in the
    // grid cell that holds it.
    float t = intersect_watertight(wr, o, v0.xyz, v1.xyz, v2.xyz, tmin, min(t_best, c.exit), uv);
    uint tri = mesh_triplet_triangle(v0, v1);
    if (t >= 0.0 && (!found || t < t_best || tri < triangle)) {
        t_best = t;
        triangle = tri;
        uv_best = uv;
        found = true;
        if (any_hit) {
            return true;
        }
        candidates_limit(mesh_accel(), c, t);
    }
    return false;
}

// Closest triangle of a mesh hit in [tmin, t_best] (object-space ray); updates t_best, a tie
// going to the lower triangle index whatever order the walk meets them in. With `any_hit`,
// returns at the first triangle hit in the range instead. Where a BVH leaf holds more than one
// candidate, each pass tests two (candidates_next_in_leaf), in the walk's order.
bool mesh_closest(GpuMesh m, vec3 o, vec3 d, float tmin, bool any_hit, inout float t_best, inout uint triangle, inout vec2 uv_best) {
    Candidates c;
    if (!candidates_begin(mesh_accel(), m.grid, m.tree, o, d, tmin, t_best, c)) {
        return false;
    }
    WatertightRay wr = watertight_ray(d);
    bool found = false;
    uint reference;
    while (candidates_next(mesh_accel(), m.grid, m.tree, c, reference)) {
        if (mesh_test(m, wr, o, tmin, any_hit, reference, c, found, t_best, triangle, uv_best)) {
            return true;
        }
        if (candidates_next_in_leaf(mesh_accel(), c, reference) &&
            mesh_test(m, wr, o, tmin, any_hit, reference, c, found, t_best, triangle, uv_best)) {
            return true;
        }
    }
    return found;
}

// Whether a hit at t on object `index`, primitive `prim`, beats the best so far (t_best on
// object `best`, primitive `primitive`; best < 0 for none yet): nearer, or as near on a lower
// object index, then a lower primitive. Coincident surfaces so show the same one through
// every accelerator.
bool hit_wins(float t, int index, uint prim, float t_best, int best, uint primitive) {
    return t < t_best || (t == t_best && best >= 0 && (index < best || (index == best && prim < primitive)));
}

// The open far end of the search for hits that can still win against the best so far: past
// t_best by one ulp once there is a best (a real hit, finite and positive), since a tie can
// win; t_best (tmax) before.
float tie_end(float t_best, int best) {
    return best >= 0 ? uintBitsToFloat(floatBitsToUint(t_best) + 1u) : t_best;
}

// The closest hit on mesh instance `index` (an object of the top level) over [tmin, tmax] of
// the ray o + t·d, where it beats the best so far (hit_wins): it becomes the best, and true.
bool instance_closest(uint index, vec3 o, vec3 d, float tmin, float tmax, inout float t_best, inout int best,
                      inout uint primitive, inout vec2 uv_best) {
    GpuInstance inst = instance_at(object_at(index).instance);
    vec3 lo, ld;
    instance_ray_at(inst, o, d, lo, ld);
    float t_local = tmax;
    uint tri;
    vec2 uv;
    if (mesh_closest(mesh_at(inst.mesh), lo, ld, tmin, false, t_local, tri, uv) && t_local > 0.0 &&
        hit_wins(t_local, int(index), tri, t_best, best, primitive)) {
        t_best = t_local;
        primitive = tri;
        uv_best = uv;
        best = int(index);
        return true;
    }
    return false;
}

// Whether mesh instance `index` lies on the ray o + t·d for t in [tmin, tmax].
bool instance_occluded(uint index, vec3 o, vec3 d, float tmin, float tmax) {
    GpuInstance inst = instance_at(object_at(index).instance);
    vec3 lo, ld;
    instance_ray_at(inst, o, d, lo, ld);
    float t_local = tmax;
    uint tri;
    vec2 uv;
    return mesh_closest(mesh_at(inst.mesh), lo, ld, tmin, true, t_local, tri, uv) && t_local > 0.0;
}

// Whether the scene holds one mesh instance (SCENE_KINDS_ONE_MESH, FrameParams::one_mesh): the
// queries then walk its mesh first, over the whole segment, before the top level and outside
// its loop (the mesh's tree bounds it), and the top level's walk passes over it. On SIMD
// implementations such as lavapipe a mesh walk inside the top level's loop costs much more
// than on its own.
bool scene_has_one_mesh() {
    return scene_has(OBJECT_MESH) && frame_uses(SCENE_KINDS_ONE_MESH);
}

// Whether the top level holds that mesh instance and nothing else: its walk is then skipped.
bool top_is_one_mesh() {
    return scene_has_one_mesh() && !scene_has_crossed() && !scene_has(OBJECT_CSG) && !scene_has(OBJECT_BLOB);
}

// Whether the loops over the top level's candidates test mesh instances.
bool top_walks_meshes() {
    return scene_has(OBJECT_MESH) && !scene_has_one_mesh();
}

// Nearest hit over the scene in (0, tmax): object index or -1, with t, the primitive (a mesh's
// triangle, or the part of an analytic object's surface) and a triangle's barycentrics. A tie
// goes to the lower object index, then the lower primitive (hit_wins).
int scene_closest(vec3 o, vec3 d, float tmax, out float t_best, out uint primitive, out vec2 uv_best) {
    int best = -1;
    t_best = tmax;
    primitive = 0u;
    uv_best = vec2(0.0);
    WatertightRay wr = watertight_ray(d);
    for (uint p = 0u; scene_has(OBJECT_PLANE) && p < frame.plane_count; ++p) {
        COUNT_TEST(OBJECT_PLANE);
        Crossings c = object_crossings(planes[p], OBJECT_PLANE, o, d, wr);
        float t;
        uint part;
        if (crossings_first(c, 0.0, t_best, t, part)) {
            t_best = t;
            best = int(planes[p]);
        }
    }
    if (scene_has_one_mesh()) {
        instance_closest(frame.one_mesh.x, o, d, 0.0, t_best, t_best, best, primitive, uv_best);
        if (top_is_one_mesh()) {
            return best;
        }
    }
    Candidates c;
    if (!candidates_begin(top_accel(), frame.top_grid, frame.top_tree, o, d, 0.0, t_best, c)) {
        return best;
    }
    // The last CSG or blob tested, and its first crossing: a ray meets one in every cell its
    // bounds overlap, and its sweep is too dear to repeat. The crossing found below an earlier,
    // larger t_best is still the first below the current one.
    SweptObject swept = swept_none();
    uint reference;
    while (candidates_next(top_accel(), frame.top_grid, frame.top_tree, c, reference)) {
        uint index = grid_reference(reference);
        uint kind = object_at(index).kind;
        if (is_swept(kind)) {
            if (swept.index != index) {
                COUNT_TEST(kind);
                swept.index = index;
                swept.hit = swept_first(index, kind, o, d, wr, 0.0, tie_end(t_best, best), swept.t, swept.part);
            }
            // A hit beyond this cell is found again in the cell that holds it.
            if (swept.hit && hit_wins(swept.t, int(index), swept.part, t_best, best, primitive) && swept.t <= c.exit) {
                t_best = swept.t;
                primitive = swept.part;
                uv_best = vec2(0.0);
                best = int(index);
                candidates_limit(top_accel(), c, t_best);
            }
        } else if (scene_has(OBJECT_MESH) && kind == OBJECT_MESH) {
            // Hits before this cell were searched in the earlier cells, which reference the
            // instance too (it is referenced by every cell its bounds overlap).
            if (top_walks_meshes() && instance_closest(index, o, d, max(c.entry, 0.0), min(t_best, c.exit), t_best, best, primitive,
                                 uv_best)) {
                candidates_limit(top_accel(), c, t_best);
            }
        } else if (scene_has_crossed()) {
            COUNT_TEST(kind);
            float t;
            uint part;
            vec2 uv;
            // A hit beyond this cell is found again in the cell that holds it.
            if (crossed_first(index, kind, o, d, wr, 0.0, tie_end(t_best, best), t, part, uv) &&
                hit_wins(t, int(index), part, t_best, best, primitive) && t <= c.exit) {
                t_best = t;
                primitive = part;
                uv_best = uv;
                best = int(index);
                candidates_limit(top_accel(), c, t_best);
            }
        }
    }
    return best;
}

// Whether anything lies on the ray in (0, tmax); stops at the first surface found.
bool scene_occluded(vec3 o, vec3 d, float tmax) {
    WatertightRay wr = watertight_ray(d);
    for (uint p = 0u; scene_has(OBJECT_PLANE) && p < frame.plane_count; ++p) {
        COUNT_TEST(OBJECT_PLANE);
        Crossings c = object_crossings(planes[p], OBJECT_PLANE, o, d, wr);
        float t;
        uint part;
        if (crossings_first(c, 0.0, tmax, t, part)) {
            return true;
        }
    }
    if (scene_has_one_mesh()) {
        bool hit = instance_occluded(frame.one_mesh.x, o, d, 0.0, tmax);
        if (hit || top_is_one_mesh()) {
            return hit;
        }
    }
    Candidates c;
    if (!candidates_begin(top_accel(), frame.top_grid, frame.top_tree, o, d, 0.0, tmax, c)) {
        return false;
    }
    // The last CSG or blob tested (all of which miss: a hit returns).
    uint swept = 0xffffffffu;
    uint reference;
    while (candidates_next(top_accel(), frame.top_grid, frame.top_tree, c, reference)) {
        uint index = grid_reference(reference);
        uint kind = object_at(index).kind;
        if (is_swept(kind)) {
            if (swept != index) {
                COUNT_TEST(kind);
                swept = index;
                float t;
                uint part;
                if (swept_first(index, kind, o, d, wr, 0.0, tmax, t, part)) {
                    return true;
                }
            }
        } else if (scene_has(OBJECT_MESH) && kind == OBJECT_MESH) {
            if (top_walks_meshes() && instance_occluded(index, o, d, max(c.entry, 0.0), min(tmax, c.exit))) {
                return true;
            }
        } else if (scene_has_crossed()) {
            COUNT_TEST(kind);
            float t;
            uint part;
            vec2 uv;
            if (crossed_first(index, kind, o, d, wr, 0.0, tmax, t, part, uv)) {
                return true;
            }
        }
    }
    return false;
}

// Material of a mesh triangle with MTL slot `slot` of an instance whose object material is
// `object_material`.
uint mesh_slot_material(GpuInstance inst, GpuMesh m, uint slot, uint object_material) {
    return inst.use_mesh_materials != 0u && m.material_base != 0xffffffffu ? m.material_base + slot : object_material;
}

// Material of a mesh triangle (by index) of an instance whose object material is `object_material`.
uint mesh_material(GpuInstance inst, GpuMesh m, uint triangle, uint object_material) {
    return mesh_slot_material(inst, m, mesh_triangle(m, triangle).w, object_material);
}

// Filters `transmit` by the mesh candidate at `reference` where the ray crosses it in the
// candidate's [entry, exit) and before t1, for mesh_transmittance; true once no light is left.
bool mesh_cross(GpuInstance inst, GpuMesh m, uint object_material, WatertightRay wr, vec3 o, float t0, float t1,
                uint reference, Candidates c, inout vec3 transmit) {
    uint at = mesh_triplet(m, reference);
    vec4 v0 = geometry_position(at);
    vec4 v1 = geometry_position(at + 1u);
    vec4 v2 = geometry_position(at + 2u);
    vec2 uv;
    COUNT_TEST(OBJECT_MESH);
    float t = intersect_watertight(wr, o, v0.xyz, v1.xyz, v2.xyz, max(c.entry, t0), c.exit, uv);
    if (t >= 0.0 && t < c.exit && t < t1) {
        // The MTL slot is the third position's w.
        transmit *= crossing_filter(mesh_slot_material(inst, m, uint(v2.w), object_material));
        return max(transmit.r, max(transmit.g, transmit.b)) <= 0.0;
    }
    return false;
}

// Light passing through a mesh between t in [t0, t1) (object-space ray); every triangle crossing
// is counted once, in the cell whose [entry, exit) holds it. Two candidates a pass where a BVH
// leaf holds them, as in mesh_closest.
vec3 mesh_transmittance(GpuInstance inst, GpuMesh m, uint object_material, vec3 o, vec3 d, float t0, float t1) {
    vec3 transmit = vec3(1.0);
    Candidates c;
    if (!candidates_begin(mesh_accel(), m.grid, m.tree, o, d, t0, t1, c)) {
        return transmit;
    }
    WatertightRay wr = watertight_ray(d);
    uint reference;
    while (candidates_next(mesh_accel(), m.grid, m.tree, c, reference)) {
        if (mesh_cross(inst, m, object_material, wr, o, t0, t1, reference, c, transmit)) {
            return vec3(0.0);
        }
        if (candidates_next_in_leaf(mesh_accel(), c, reference) &&
            mesh_cross(inst, m, object_material, wr, o, t0, t1, reference, c, transmit)) {
            return vec3(0.0);
        }
    }
    return transmit;
}

// Light passing through mesh instance `index` (an object of the top level) between t in
// [t0, t1) of the ray o + t·d.
vec3 instance_transmittance(uint index, vec3 o, vec3 d, float t0, float t1) {
    GpuInstance inst = instance_at(object_at(index).instance);
    vec3 lo, ld;
    instance_ray_at(inst, o, d, lo, ld);
    return mesh_transmittance(inst, mesh_at(inst.mesh), object_at(index).material, lo, ld, t0, t1);
}

// Light that passes from o to o + d (t in (0, 1)). Opaque shadows: any surface blocks, and the
// walk stops at the first. Filtered shadows: every surface crossing multiplies the light by its
// material's kt·Ot (as POV-Ray's filter does), so a closed glass solid, crossed twice, casts a
// tinted, lighter shadow; the walk stops once the light is fully blocked.
vec3 shadow_transmittance(vec3 o, vec3 d) {
    vec3 transmit = vec3(1.0);
    WatertightRay wr = watertight_ray(d);
    for (uint p = 0u; scene_has(OBJECT_PLANE) && p < frame.plane_count; ++p) {
        uint index = planes[p];
        COUNT_TEST(OBJECT_PLANE);
        uint n = crossings_count(object_crossings(index, OBJECT_PLANE, o, d, wr), 0.0, 1.0, -T_INFINITY, T_INFINITY);
        if (n > 0u) {
            transmit *= filter_power(crossing_filter(object_at(index).material), n);
        }
    }
    if (max(transmit.r, max(transmit.g, transmit.b)) <= 0.0) {
        return vec3(0.0);
    }
    if (scene_has_one_mesh()) {
        transmit *= instance_transmittance(frame.one_mesh.x, o, d, 0.0, 1.0);
        if (top_is_one_mesh()) {
            return transmit;
        }
        if (max(transmit.r, max(transmit.g, transmit.b)) <= 0.0) {
            return vec3(0.0);
        }
    }
    Candidates c;
    if (!candidates_begin(top_accel(), frame.top_grid, frame.top_tree, o, d, 0.0, 1.0, c)) {
        return transmit;
    }
    uint reference;
    while (candidates_next(top_accel(), frame.top_grid, frame.top_tree, c, reference)) {
        uint index = grid_reference(reference);
        uint kind = object_at(index).kind;
        if (scene_has(OBJECT_MESH) && kind == OBJECT_MESH) {
            if (top_walks_meshes()) {
                transmit *= instance_transmittance(index, o, d, max(c.entry, 0.0), min(c.exit, 1.0));
            }
        } else if (scene_has_crossed() || is_swept(kind)) {
            COUNT_TEST(kind);
            // Each crossing is counted once, in the cell whose [entry, exit) holds it.
            transmit *= object_transmittance(index, kind, o, d, wr, 0.0, 1.0, c.entry, c.exit);
        }
        if (max(transmit.r, max(transmit.g, transmit.b)) <= 0.0) {
            return vec3(0.0);
        }
    }
    return transmit;
}

#endif
