// The geometry and acceleration arrays — mesh positions, normals and triangles, grid cells,
// references and tree nodes — and the one layer of accessors every kernel reads them through.
//
// Each array is read through a descriptor-bound storage buffer when it fits
// maxStorageBufferRange, and by buffer device address (VK_KHR_buffer_device_address) when it
// does not. Bound loads are the faster of the two on lavapipe (2–3×; both are loops over the
// lanes there). The host picks the path per array and per renderer (src/render/buffers.rs,
// `GeometryAccess`) and hands it over as the bits of a specialization constant, so the driver
// compiles only the path in use.
//
// On a CPU device each array is read through a uniform texel buffer instead (its bit set in
// TEXEL_ARRAYS, bindings.glsl): llvmpipe fetches texels for all lanes at once.
#ifndef LUCH_GEOMETRY_ARRAYS_GLSL
#define LUCH_GEOMETRY_ARRAYS_GLSL

#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require

#include "bindings.glsl"

// Bit GEOMETRY_ARRAY_* set: that array is reached by device address, not through its binding.
layout(constant_id = SPEC_ADDRESSED_ARRAYS) const uint ADDRESSED_ARRAYS = 0u;

layout(std430, set = 0, binding = BINDING_POSITIONS) readonly buffer PositionBlock { vec4 bound_positions[]; };
layout(std430, set = 0, binding = BINDING_NORMALS) readonly buffer NormalBlock { vec4 bound_normals[]; };
layout(std430, set = 0, binding = BINDING_TRIANGLES) readonly buffer TriangleBlock { uvec4 bound_triangles[]; };
layout(std430, set = 0, binding = BINDING_CELLS) readonly buffer CellBlock { uvec2 bound_cells[]; };
layout(std430, set = 0, binding = BINDING_REFERENCES) readonly buffer ReferenceBlock { uint bound_references[]; };
layout(std430, set = 0, binding = BINDING_NODES) readonly buffer NodeBlock { uvec4 bound_nodes[]; };

layout(set = 0, binding = BINDING_TEXEL_POSITIONS) uniform textureBuffer texel_positions;
layout(set = 0, binding = BINDING_TEXEL_NORMALS) uniform textureBuffer texel_normals;
layout(set = 0, binding = BINDING_TEXEL_TRIANGLES) uniform utextureBuffer texel_triangles;
layout(set = 0, binding = BINDING_TEXEL_CELLS) uniform utextureBuffer texel_cells;
layout(set = 0, binding = BINDING_TEXEL_REFERENCES) uniform utextureBuffer texel_references;
layout(set = 0, binding = BINDING_TEXEL_NODES) uniform utextureBuffer texel_nodes;

layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer Vec4Array { vec4 items[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer UVec4Array { uvec4 items[]; };
layout(buffer_reference, std430, buffer_reference_align = 8) readonly buffer UVec2Array { uvec2 items[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer UintArray { uint items[]; };

// References are built inside each expression, never kept in locals: glslang 11 leaves
// function-local buffer-reference variables without the AliasedPointer decoration SPIR-V requires.

// Vertex position (xyz, w = 1) by index into the shared vertex array.
vec4 geometry_position(uint i) {
    if ((TEXEL_ARRAYS & GEOMETRY_ARRAY_POSITIONS) != 0u) {
        return texelFetch(texel_positions, int(i));
    }
    return (ADDRESSED_ARRAYS & GEOMETRY_ARRAY_POSITIONS) != 0u
               ? Vec4Array(frame.positions_normals_address.xy).items[i]
               : bound_positions[i];
}

// Vertex normal (xyz, w = 0; zero when the mesh has none), by the same index as its position.
vec4 geometry_normal(uint i) {
    if ((TEXEL_ARRAYS & GEOMETRY_ARRAY_NORMALS) != 0u) {
        return texelFetch(texel_normals, int(i));
    }
    return (ADDRESSED_ARRAYS & GEOMETRY_ARRAY_NORMALS) != 0u
               ? Vec4Array(frame.positions_normals_address.zw).items[i]
               : bound_normals[i];
}

// Triangle: three vertex indices relative to its mesh's first vertex, and its MTL slot in w.
uvec4 geometry_triangle(uint i) {
    if ((TEXEL_ARRAYS & GEOMETRY_ARRAY_TRIANGLES) != 0u) {
        return texelFetch(texel_triangles, int(i));
    }
    return (ADDRESSED_ARRAYS & GEOMETRY_ARRAY_TRIANGLES) != 0u
               ? UVec4Array(frame.triangles_cells_address.xy).items[i]
               : bound_triangles[i];
}

// Grid cell: (first reference, reference count), by index into the shared cell array.
uvec2 grid_cell(uint i) {
    if ((TEXEL_ARRAYS & GEOMETRY_ARRAY_CELLS) != 0u) {
        return texelFetch(texel_cells, int(i)).xy;
    }
    return (ADDRESSED_ARRAYS & GEOMETRY_ARRAY_CELLS) != 0u
               ? UVec2Array(frame.triangles_cells_address.zw).items[i]
               : bound_cells[i];
}

// Grid or tree reference: a primitive index, by index into the shared reference array.
uint grid_reference(uint i) {
    if ((TEXEL_ARRAYS & GEOMETRY_ARRAY_REFERENCES) != 0u) {
        return texelFetch(texel_references, int(i)).x;
    }
    return (ADDRESSED_ARRAYS & GEOMETRY_ARRAY_REFERENCES) != 0u
               ? UintArray(frame.references_nodes_address.xy).items[i]
               : bound_references[i];
}

// One 16-byte word of the shared tree-node array (a BVH node is two: bvh_walk.glsl).
uvec4 accel_node(uint i) {
    if ((TEXEL_ARRAYS & GEOMETRY_ARRAY_NODES) != 0u) {
        return texelFetch(texel_nodes, int(i));
    }
    return (ADDRESSED_ARRAYS & GEOMETRY_ARRAY_NODES) != 0u
               ? UVec4Array(frame.references_nodes_address.zw).items[i]
               : bound_nodes[i];
}

// Which level's module-scope walk state (stack or frames) a walk of tree t takes: 0 for the top
// level's tree, 1 for a mesh's, whose walk runs nested inside the top level's. The state is at
// module scope because an array inside a walk's state struct is copied in and out of every call
// that takes the struct, and llvmpipe keeps such arrays in scratch memory, lane by lane
// (docs/BENCHMARKS.md: 1.2–10× faster walks).
uint tree_walk_level(GpuTree t) {
    return t.nodes.x == frame.top_tree.nodes.x ? 0u : 1u;
}

#endif
