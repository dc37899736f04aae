// Uniform-grid traversal: the 3D-DDA of Amanatides & Woo 1987, "A Fast Voxel Traversal
// Algorithm for Ray Tracing", over a two-level structure — a top-level grid over the scene's
// bounded objects (spheres, triangles, mesh instances) and one grid per mesh in its object space.
// src/accel/traverse.rs is the CPU reference of the same walk.
#ifndef LUCH_GRID_GLSL
#define LUCH_GRID_GLSL

#include "geometry_arrays.glsl"
#include "intersect.glsl"

// Traversal cost of the invocation's queries, counted only in the AOV variants: every cell a
// walk visits (top-level and mesh grids) and every primitive intersection test (planes, spheres,
// triangles, mesh triangles). src/render/traversal_reference.rs counts the same on the CPU.
#if AOV
uint cost_cells = 0u;
uint cost_tests = 0u;
#define COUNT_CELL() (++cost_cells)
#define COUNT_TEST() (++cost_tests)
#else
#define COUNT_CELL()
#define COUNT_TEST()
#endif

// The state of a walk through one grid along o + t·d.
struct GridWalk {
    ivec3 cell;
    ivec3 step;
    vec3 t_next;   // t at which the walk crosses into the next cell along each axis
    vec3 t_delta;  // t between two boundaries along each axis
    float t_entry; // t where the current cell begins
    float t_end;   // t where the walk ends (grid exit or tmax)
    int budget;    // cells left before the walk must have ended (guards against NaN input)
};

// Clips [tmin, tmax] to the grid's box (slab test); false when the ray misses it. Axis-parallel
// rays (d component 0) are inside a slab or miss it outright, without dividing by zero.
bool grid_walk_begin(GpuGrid g, vec3 o, vec3 d, float tmin, float tmax, out GridWalk w) {
    float t0 = tmin;
    float t1 = tmax;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (o[a] < g.min[a] || o[a] > g.max[a]) {
                return false;
            }
        } else {
            float inv = 1.0 / d[a];
            float near = (g.min[a] - o[a]) * inv;
            float far = (g.max[a] - o[a]) * inv;
            t0 = max(t0, min(near, far));
            t1 = min(t1, max(near, far));
        }
    }
    if (!(t0 <= t1)) {
        return false;
    }
    ivec3 res = ivec3(g.resolution.xyz);
    vec3 p = o + t0 * d;
    w.cell = clamp(ivec3(floor((p - g.min.xyz) / g.cell_size.xyz)), ivec3(0), res - 1);
    for (int a = 0; a < 3; ++a) {
        if (d[a] > 0.0) {
            w.step[a] = 1;
            w.t_next[a] = (g.min[a] + float(w.cell[a] + 1) * g.cell_size[a] - o[a]) / d[a];
            w.t_delta[a] = g.cell_size[a] / d[a];
        } else if (d[a] < 0.0) {
            w.step[a] = -1;
            w.t_next[a] = (g.min[a] + float(w.cell[a]) * g.cell_size[a] - o[a]) / d[a];
            w.t_delta[a] = -g.cell_size[a] / d[a];
        } else {
            w.step[a] = 0;
            w.t_next[a] = T_INFINITY;
            w.t_delta[a] = T_INFINITY;
        }
    }
    w.t_entry = t0;
    w.t_end = t1;
    w.budget = res.x + res.y + res.z + 3;
    return true;
}

// Where the current cell ends along the ray.
float grid_walk_exit(GridWalk w) {
    return min(min(w.t_next.x, min(w.t_next.y, w.t_next.z)), w.t_end);
}

// Index of the current cell in the grid's cell array.
uint grid_walk_cell(GpuGrid g, GridWalk w) {
    uvec3 c = uvec3(w.cell);
    return g.resolution.w + c.x + g.resolution.x * (c.y + g.resolution.y * c.z);
}

// Steps into the next cell; false when the walk has ended. Ties go to x, then y, then z.
// Component selects instead of indexing by the axis: a per-invocation index into a vector is
// slow on SIMD implementations.
bool grid_walk_next(GpuGrid g, inout GridWalk w) {
    float exit_t = grid_walk_exit(w);
    if (exit_t >= w.t_end || --w.budget <= 0) {
        return false;
    }
    bool x = w.t_next.x <= w.t_next.y && w.t_next.x <= w.t_next.z;
    bool y = !x && w.t_next.y <= w.t_next.z;
    bvec3 axis = bvec3(x, y, !x && !y);
    w.cell += w.step * ivec3(axis);
    if (any(lessThan(w.cell, ivec3(0))) || any(greaterThanEqual(w.cell, ivec3(g.resolution.xyz)))) {
        return false;
    }
    w.t_entry = x ? w.t_next.x : (y ? w.t_next.y : w.t_next.z);
    w.t_next = mix(w.t_next, w.t_next + w.t_delta, axis);
    return true;
}

// Per-ray constants of the watertight ray–triangle test of Woop, Benthin & Wald 2013,
// "Watertight Ray/Triangle Intersection" (JCGT 2(1)): shear the ray onto +z. The axis
// permutation is kept as one-hot vectors (dot products), not indices, for SIMD speed.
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

// t in [tmin, tmax] and barycentrics (u, v) of v1 and v2; -1 on a miss. Edges shared by two
// triangles are hit by exactly one side or both, never by neither.
float intersect_watertight(WatertightRay r, vec3 o, vec3 v0, vec3 v1, vec3 v2, float tmin, float tmax, out vec2 uv) {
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
        return -1.0;
    }
    float det = u + v + w;
    if (det == 0.0) {
        return -1.0;
    }
    float t = r.shear.z * (u * az + v * bz + w * cz) / det;
    if (!(t >= tmin && t <= tmax)) {
        return -1.0;
    }
    uv = vec2(v, w) / det;
    return t;
}

// The three vertices of a mesh triangle (object space) and its MTL material slot in w.
uvec4 mesh_triangle(GpuMesh m, uint triangle) {
    return geometry_triangle(m.triangle_base + triangle);
}

vec3 mesh_vertex(GpuMesh m, uint index) {
    return geometry_position(m.vertex_base + index).xyz;
}

// Closest triangle of a mesh hit in [tmin, t_best] (object-space ray); updates t_best. With
// `any_hit`, returns at the first triangle hit in the range instead.
bool mesh_closest(GpuMesh m, vec3 o, vec3 d, float tmin, bool any_hit, inout float t_best, inout uint triangle, inout vec2 uv_best) {
    GridWalk w;
    if (!grid_walk_begin(m.grid, o, d, tmin, t_best, w)) {
        return false;
    }
    WatertightRay wr = watertight_ray(d);
    bool found = false;
    do {
        COUNT_CELL();
        float cell_exit = grid_walk_exit(w);
        uvec2 range = grid_cell(grid_walk_cell(m.grid, w));
        for (uint i = 0u; i < range.y; ++i) {
            uint tri = grid_reference(m.grid.reference_base.x + range.x + i);
            uvec4 idx = mesh_triangle(m, tri);
            vec2 uv;
            COUNT_TEST();
            float t = intersect_watertight(wr, o, mesh_vertex(m, idx.x), mesh_vertex(m, idx.y), mesh_vertex(m, idx.z),
                                           tmin, min(t_best, cell_exit), uv);
            // The test's range ends at this cell's exit: a hit beyond it is found again in the
            // cell that holds it.
            if (t >= 0.0) {
                t_best = t;
                triangle = tri;
                uv_best = uv;
                found = true;
                if (any_hit) {
                    return true;
                }
            }
        }
        if (found && t_best <= cell_exit) {
            break;
        }
    } while (grid_walk_next(m.grid, w));
    return found;
}

// The object-space ray of an instance.
void instance_ray(GpuInstance inst, vec3 o, vec3 d, out vec3 lo, out vec3 ld) {
    vec4 o4 = vec4(o, 1.0);
    vec4 d4 = vec4(d, 0.0);
    lo = vec3(dot(inst.world_to_object[0], o4), dot(inst.world_to_object[1], o4), dot(inst.world_to_object[2], o4));
    ld = vec3(dot(inst.world_to_object[0], d4), dot(inst.world_to_object[1], d4), dot(inst.world_to_object[2], d4));
}

// Nearest hit over the scene in (0, tmax): object index or -1, with t, triangle and barycentrics.
int scene_closest(vec3 o, vec3 d, float tmax, out float t_best, out uint triangle, out vec2 uv_best) {
    int best = -1;
    t_best = tmax;
    triangle = 0u;
    uv_best = vec2(0.0);
    for (uint p = 0u; p < frame.plane_count; ++p) {
        vec2 uv;
        COUNT_TEST();
        float t = intersect_object(objects[planes[p]], o, d, 0.0, t_best, uv);
        if (t > 0.0) {
            t_best = t;
            best = int(planes[p]);
        }
    }
    GridWalk w;
    if (!grid_walk_begin(frame.top_grid, o, d, 0.0, t_best, w)) {
        return best;
    }
    WatertightRay wr = watertight_ray(d);
    do {
        COUNT_CELL();
        float cell_entry = w.t_entry;
        float cell_exit = grid_walk_exit(w);
        uvec2 range = grid_cell(grid_walk_cell(frame.top_grid, w));
        for (uint i = 0u; i < range.y; ++i) {
            uint index = grid_reference(frame.top_grid.reference_base.x + range.x + i);
            GpuObject obj = objects[index];
            float limit = min(t_best, cell_exit);
            if (obj.kind == OBJECT_MESH) {
                GpuInstance inst = instances[obj.instance];
                vec3 lo, ld;
                instance_ray(inst, o, d, lo, ld);
                // Hits before this cell were searched in the earlier cells, which reference the
                // instance too (it is referenced by every cell its bounds overlap).
                float t_local = limit;
                uint tri;
                vec2 uv;
                if (mesh_closest(meshes[inst.mesh], lo, ld, max(cell_entry, 0.0), false, t_local, tri, uv) && t_local > 0.0 &&
                    t_local < t_best) {
                    t_best = t_local;
                    triangle = tri;
                    uv_best = uv;
                    best = int(index);
                }
            } else if (obj.kind == OBJECT_TRIANGLE) {
                vec2 uv;
                COUNT_TEST();
                float t = intersect_watertight(wr, o, obj.a.xyz, obj.b.xyz, obj.c.xyz, 0.0, limit, uv);
                if (t > 0.0 && t < t_best) {
                    t_best = t;
                    triangle = 0u;
                    uv_best = uv;
                    best = int(index);
                }
            } else {
                vec2 uv;
                COUNT_TEST();
                float t = intersect_object(obj, o, d, 0.0, t_best, uv);
                if (t > 0.0 && t <= cell_exit) {
                    t_best = t;
                    triangle = 0u;
                    uv_best = uv;
                    best = int(index);
                }
            }
        }
        if (best >= 0 && t_best <= cell_exit) {
            break;
        }
    } while (grid_walk_next(frame.top_grid, w));
    return best;
}

// Whether anything lies on the ray in (0, tmax); stops at the first surface found.
bool scene_occluded(vec3 o, vec3 d, float tmax) {
    for (uint p = 0u; p < frame.plane_count; ++p) {
        vec2 uv;
        COUNT_TEST();
        if (intersect_object(objects[planes[p]], o, d, 0.0, tmax, uv) > 0.0) {
            return true;
        }
    }
    GridWalk w;
    if (!grid_walk_begin(frame.top_grid, o, d, 0.0, tmax, w)) {
        return false;
    }
    WatertightRay wr = watertight_ray(d);
    do {
        COUNT_CELL();
        float cell_entry = w.t_entry;
        float cell_exit = grid_walk_exit(w);
        uvec2 range = grid_cell(grid_walk_cell(frame.top_grid, w));
        for (uint i = 0u; i < range.y; ++i) {
            GpuObject obj = objects[grid_reference(frame.top_grid.reference_base.x + range.x + i)];
            vec2 uv;
            if (obj.kind == OBJECT_MESH) {
                GpuInstance inst = instances[obj.instance];
                vec3 lo, ld;
                instance_ray(inst, o, d, lo, ld);
                float t_local = min(tmax, cell_exit);
                uint tri;
                if (mesh_closest(meshes[inst.mesh], lo, ld, max(cell_entry, 0.0), true, t_local, tri, uv) && t_local > 0.0) {
                    return true;
                }
            } else if (obj.kind == OBJECT_TRIANGLE) {
                COUNT_TEST();
                if (intersect_watertight(wr, o, obj.a.xyz, obj.b.xyz, obj.c.xyz, 0.0, tmax, uv) > 0.0) {
                    return true;
                }
            } else {
                COUNT_TEST();
                if (intersect_object(obj, o, d, 0.0, tmax, uv) > 0.0) {
                    return true;
                }
            }
        }
    } while (grid_walk_next(frame.top_grid, w));
    return false;
}

// Filter of one surface crossing: 0 for opaque surfaces (or opaque shadows), else kt·Ot.
vec3 crossing_filter(uint material) {
    GpuMaterial m = materials[material];
    float kt = m.shininess_kr_kt_ior.z;
    if (frame.shadow_mode == SHADOWS_OPAQUE || kt <= 0.0) {
        return vec3(0.0);
    }
    return kt * m.transmission_color_specular.rgb;
}

// Material of a mesh triangle of an instance whose object material is `object_material`.
uint mesh_material(GpuInstance inst, GpuMesh m, uint triangle, uint object_material) {
    if (inst.use_mesh_materials != 0u && m.material_base != 0xffffffffu) {
        return m.material_base + mesh_triangle(m, triangle).w;
    }
    return object_material;
}

// Light passing through a mesh between t in [t0, t1) (object-space ray); every triangle crossing
// is counted once, in the cell whose [entry, exit) holds it.
vec3 mesh_transmittance(GpuInstance inst, GpuMesh m, uint object_material, vec3 o, vec3 d, float t0, float t1) {
    vec3 transmit = vec3(1.0);
    GridWalk w;
    if (!grid_walk_begin(m.grid, o, d, t0, t1, w)) {
        return transmit;
    }
    WatertightRay wr = watertight_ray(d);
    do {
        COUNT_CELL();
        float cell_entry = w.t_entry;
        float cell_exit = grid_walk_exit(w);
        uvec2 range = grid_cell(grid_walk_cell(m.grid, w));
        for (uint i = 0u; i < range.y; ++i) {
            uint tri = grid_reference(m.grid.reference_base.x + range.x + i);
            uvec4 idx = mesh_triangle(m, tri);
            vec2 uv;
            COUNT_TEST();
            float t = intersect_watertight(wr, o, mesh_vertex(m, idx.x), mesh_vertex(m, idx.y), mesh_vertex(m, idx.z),
                                           max(cell_entry, t0), cell_exit, uv);
            if (t >= 0.0 && t < cell_exit && t < t1) {
                transmit *= crossing_filter(mesh_material(inst, m, tri, object_material));
                if (max(transmit.r, max(transmit.g, transmit.b)) <= 0.0) {
                    return vec3(0.0);
                }
            }
        }
    } while (grid_walk_next(m.grid, w));
    return transmit;
}

// Light that passes from o to o + d (t in (0, 1)). Opaque shadows: any surface blocks, and the
// walk stops at the first. Filtered shadows: every crossing multiplies the light by its
// material's kt·Ot (as POV-Ray's filter does), so a glass sphere, crossed twice, casts a tinted,
// lighter shadow; the walk stops once the light is fully blocked.
vec3 shadow_transmittance(vec3 o, vec3 d) {
    vec3 transmit = vec3(1.0);
    for (uint p = 0u; p < frame.plane_count; ++p) {
        GpuObject obj = objects[planes[p]];
        vec2 uv;
        COUNT_TEST();
        if (intersect_object(obj, o, d, 0.0, 1.0, uv) > 0.0) {
            transmit *= crossing_filter(obj.material);
        }
    }
    if (max(transmit.r, max(transmit.g, transmit.b)) <= 0.0) {
        return vec3(0.0);
    }
    GridWalk w;
    if (!grid_walk_begin(frame.top_grid, o, d, 0.0, 1.0, w)) {
        return transmit;
    }
    WatertightRay wr = watertight_ray(d);
    do {
        COUNT_CELL();
        float cell_entry = w.t_entry;
        float cell_exit = grid_walk_exit(w);
        uvec2 range = grid_cell(grid_walk_cell(frame.top_grid, w));
        for (uint i = 0u; i < range.y; ++i) {
            uint index = grid_reference(frame.top_grid.reference_base.x + range.x + i);
            GpuObject obj = objects[index];
            uint crossings = 0u;
            if (obj.kind == OBJECT_MESH) {
                GpuInstance inst = instances[obj.instance];
                vec3 lo, ld;
                instance_ray(inst, o, d, lo, ld);
                transmit *= mesh_transmittance(inst, meshes[inst.mesh], obj.material, lo, ld, max(cell_entry, 0.0), min(cell_exit, 1.0));
            } else if (obj.kind == OBJECT_SPHERE) {
                float r0, r1;
                COUNT_TEST();
                if (sphere_roots(o, d, obj.a, r0, r1)) {
                    crossings = uint(r0 > 0.0 && r0 < 1.0 && r0 >= cell_entry && r0 < cell_exit)
                              + uint(r1 > 0.0 && r1 < 1.0 && r1 >= cell_entry && r1 < cell_exit);
                }
            } else {
                vec2 uv;
                COUNT_TEST();
                float t = intersect_watertight(wr, o, obj.a.xyz, obj.b.xyz, obj.c.xyz, max(cell_entry, 0.0), cell_exit, uv);
                crossings = uint(t > 0.0 && t < 1.0 && t < cell_exit);
            }
            if (crossings > 0u) {
                vec3 f = crossing_filter(obj.material);
                transmit *= crossings == 2u ? f * f : f;
            }
            if (max(transmit.r, max(transmit.g, transmit.b)) <= 0.0) {
                return vec3(0.0);
            }
        }
    } while (grid_walk_next(frame.top_grid, w));
    return transmit;
}

#endif
