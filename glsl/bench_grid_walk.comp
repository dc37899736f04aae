#version 460
// Benchmark kernel (`luch bench --suite kernels`): the two-level 3D-DDA of closest_hit without
// a primitive test — every top-level cell the ray crosses, and for each mesh instance a cell
// references, every cell of the mesh grid from the ray's entry to its exit, loading each cell's
// range and references. closest_hit stops at the cell of its hit and this walk goes on to the
// exit, so beside closest_hit it bounds the walk's share from above. Built with
// DDA_ONLY, it steps through the same cells without loading them: the cost of the DDA itself.
#include "queries.glsl"
#ifndef DDA_ONLY
#define DDA_ONLY 0
#endif

layout(local_size_x = WORKGROUP_SIZE, local_size_x_id = SPEC_WORKGROUP_SIZE) in;

// Cells walked and references loaded in a mesh's grid along the object-space ray.
uvec2 walk_mesh(GpuMesh m, vec3 o, vec3 d, float t0, float t1) {
    GridWalk w;
    uvec2 seen = uvec2(0u);
    if (!grid_walk_begin(m.grid, o, d, t0, t1, w)) {
        return seen;
    }
    do {
#if DDA_ONLY
        seen.x += grid_walk_cell(m.grid, w);
        uvec2 range = uvec2(0u);
#else
        uvec2 range = grid_cell(grid_walk_cell(m.grid, w));
#endif
        seen.x += 1u;
        for (uint i = 0u; i < range.y; ++i) {
            seen.y += grid_reference(m.grid.reference_base.x + range.x + i) == 0xffffffffu ? 0u : 1u;
        }
    } while (grid_walk_next(m.grid, w));
    return seen;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= counters.ray_count[pc.bounce & 1u]) {
        return;
    }
    RayItem ray = rays_in[i];
    uvec2 seen = uvec2(0u);
    GridWalk w;
    if (grid_walk_begin(frame.top_grid, ray.origin, ray.direction, 0.0, ray.tmax, w)) {
        do {
            float cell_entry = w.t_entry;
            float cell_exit = grid_walk_exit(w);
            uvec2 range = grid_cell(grid_walk_cell(frame.top_grid, w));
            seen.x += 1u;
            for (uint k = 0u; k < range.y; ++k) {
                GpuObject obj = object_at(grid_reference(frame.top_grid.reference_base.x + range.x + k));
                if (obj.kind == OBJECT_MESH) {
                    GpuInstance inst = instance_at(obj.instance);
                    vec3 lo, ld;
                    instance_ray(inst, ray.origin, ray.direction, lo, ld);
                    seen += walk_mesh(mesh_at(inst.mesh), lo, ld, max(cell_entry, 0.0), cell_exit);
                }
            }
        } while (grid_walk_next(frame.top_grid, w));
    }
    HitItem hit;
    hit.t = float(seen.x);
    hit.object = seen.y;
    hit.primitive = 0u;
    hit.u = 0.0;
    hit.v = 0.0;
    hit.pad0 = 0u;
    hits[i] = hit;
}
