// GPU structs. Each mirrors a #[repr(C)] struct in src/gpu/types.rs (named in its comment);
// tests/gpu_layout.rs checks every offset and stride here against the Rust side.
#ifndef LUCH_TYPES_GLSL
#define LUCH_TYPES_GLSL

// T_INFINITY, "no limit" for ray distances, comes as a macro from src/gpu/constants.rs.

// Rust: gpu::GpuGrid
struct GpuGrid {
    vec4 min;
    vec4 max;
    vec4 cell_size;
    uvec4 resolution;      // nx, ny, nz, first cell
    uvec4 reference_base;  // x: first reference
};

// Rust: gpu::GpuTree
struct GpuTree {
    vec4 min;
    vec4 max;
    uvec4 nodes;           // first node word, node count (0: empty), first reference, depth
};

// Rust: gpu::GpuMesh
struct GpuMesh {
    GpuGrid grid;
    GpuTree tree;
    uint vertex_base;
    uint triangle_base;
    uint material_base;    // first MTL material, or 0xffffffff
    uint has_normals;
    uint triplet_base;     // first vertex triplet in the position array
    uint pad0;
    uint pad1;
    uint pad2;
};

// Rust: gpu::GpuInstance — the transform of a mesh instance or of an analytic object.
struct GpuInstance {
    vec4 world_to_object[3];  // rows of M^-1 (3x4)
    vec4 normal_to_world[3];  // rows of (M^-1)^T (3x3 in xyz)
    uint mesh;                // mesh objects: the mesh placed
    uint object;
    uint use_mesh_materials;
    uint motion;              // index of the motion record (rows (v, θ), (c, 0), (axis, 0)); 0: static
};

// Rust: gpu::FrameParams (uniform, std140)
struct FrameParams {
    vec4 camera_origin;   // xyz; w = ray offset epsilon (scene units)
    vec4 camera_forward;  // xyz unit; w = tan(half horizontal fov)
    vec4 camera_right;    // xyz unit; w = tan(half vertical fov)
    vec4 camera_up;       // xyz unit; w unused
    vec4 background;      // rgb; w unused
    vec4 ambient;         // rgb global ambient Ia; w unused
    uint width;
    uint height;
    uint object_count;
    uint light_count;
    uint max_depth;
    uint shadow_mode;
    uint ray_capacity;
    uint shadow_capacity;
    float min_contribution;
    uint output_encoding;
    uint pixel_count;
    uint plane_count;
    GpuGrid top_grid;
    GpuTree top_tree;
    uvec4 positions_normals_address;
    uvec4 triangles_cells_address;
    uvec4 references_nodes_address;
    uvec4 sampling;       // seed, samples per pixel axis (adaptive: depth), SAMPLER_*, FILTER_*
    vec4 lens_filter;     // lens radius, focus distance, filter radius (pixels), adaptive threshold
    vec4 shutter;         // open, close; zw unused
    uvec4 effects;        // EFFECT_* bits, shadow rays per hit at most; zw unused
    vec4 fog;             // rgb colour; w 1 / distance (0: no fog)
    vec4 fog_height;      // x height falloff h (0: uniform fog); yzw unused
    uvec4 one_mesh;       // x the scene's one mesh instance (SCENE_KINDS_ONE_MESH); yzw unused
};

// Rust: gpu::GpuObject
struct GpuObject {
    vec4 a;          // parameters, as the kind's unit packs them (glsl/common/shapes/<kind>.glsl)
    vec4 b;
    vec4 c;
    vec4 d;
    uint kind;       // OBJECT_*
    uint material;
    uint instance;   // index into instances[]: the object's transform; NO_INSTANCE: world space
    uint program;    // a CSG leaf: the postfix operations after it (csg.glsl); else 0
};

// Rust: gpu::GpuMaterial
struct GpuMaterial {
    vec4 color_ambient;                // Od, ka
    vec4 specular_color_diffuse;       // Os, kd
    vec4 transmission_color_specular;  // Ot, ks
    vec4 checker_color_size;           // second checker colour, cell size (0: no checker)
    vec4 shininess_kr_kt_ior;          // n, kr, kt, index of refraction
    vec4 roughness;                    // reflection, transmission roughness in [0, 1]; zw unused
};

// Rust: gpu::GpuLight
struct GpuLight {
    vec4 position;     // xyz centre; w unused
    vec4 intensity;    // rgb = colour * intensity (Ip) / samples: one shadow ray's share
    vec4 attenuation;  // c0, c1, c2; w unused
    vec4 axis_u;       // rectangle: edge1; disk: radius * u; w: sphere radius
    vec4 axis_v;       // rectangle: edge2; disk: radius * v (u, v, normal right-handed)
    uint shape;        // LIGHT_*
    uint samples;      // shadow rays per shading sample
    uint strata_x;     // the first strata_x * strata_y samples are jittered on that grid
    uint strata_y;
};

// Rust: gpu::RayItem — one ray of a bounce queue.
struct RayItem {
    vec3 origin;
    uint pixel;
    vec3 direction;  // unit length from the wavefront; any length in batch queries (t counts it)
    uint depth;
    vec3 weight;     // product of kr / kt·Ot along the path from the camera
    float tmax;      // farthest distance searched, in units of direction
};

// Rust: gpu::HitItem — closest hit of the ray at the same queue index.
struct HitItem {
    float t;         // distance along the ray; < 0 for a miss
    uint object;     // 0xffffffff for a miss
    uint primitive;  // triangle index within a mesh
    float u;         // barycentrics of the triangle's second and third vertices
    float v;
    uint pad0;
};

// Rust: gpu::ShadowRay — an unoccluded contribution waiting for its visibility test.
struct ShadowRay {
    vec3 origin;
    uint pixel;
    vec3 to_light;      // light position - origin: the light sits at t = 1
    float pad0;
    vec3 contribution;  // what reaches the pixel if nothing blocks the light
    float pad1;
};

// Rust: gpu::QueueCounters
struct QueueCounters {
    uint ray_count[2];     // queue sizes, ping-pong by bounce & 1
    uint shadow_count;
    uint pad0;
    uvec4 ray_dispatch;    // VkDispatchIndirectCommand for the bounce's ray kernels
    uvec4 shadow_dispatch; // VkDispatchIndirectCommand for the shadow test
};

// Rust: gpu::BounceStats — per wave, per bounce.
struct BounceStats {
    uint rays;              // rays traced at this bounce
    uint hits;
    uint misses;
    uint spawned;           // secondary rays asked for by this bounce's shading
    uint cut_depth;         // ... not traced: past max_depth
    uint cut_contribution;  // ... not traced: weight below min_contribution
    uint dropped;           // ... lost: next queue full
    uint shadow_rays;       // shadow rays queued
    uint shadow_unoccluded; // shadow rays that reached their light (possibly filtered)
    uint shadow_dropped;    // shadow rays lost: shadow queue full
    uint kind_tests[OBJECT_KIND_COUNT];  // primitive tests by OBJECT_* code (AOV variants only)
};

// Rust: gpu::AovPixel — what the AOV kernel variants record per pixel.
struct AovPixel {
    uint cells;        // grid cells visited by the pixel's rays and shadow rays
    uint tests;        // primitive intersection tests of those walks
    uint rays;         // rays in the pixel's ray tree (camera and secondary)
    uint shadow_rays;  // shadow rays tested for the pixel
    uint intervals;    // leaf crossings the CSG sweeps of those walks took
    uint pad0;
    uint pad1;
    uint pad2;
    vec4 normal_depth; // first hit: shading normal facing the camera ray, and its distance
    vec4 albedo;       // first hit: diffuse colour Od; w = 1 on a hit, 0 on a miss
};

// Rust: gpu::PushConstants
struct PushConstants {
    uint bounce;
    uint wave_slot;
    uint first_pixel;   // first sample slot of the wave
    uint pixel_count;   // slots in the wave
    uint sample_index;  // the pass: which sample of each pixel
    int tile_x0;        // image pixel of the tile's slot 0
    int tile_y0;
    uint tile_stride;   // slots per row of the tile's sample film
    uint tile_width;    // pixels per row of the tile (without its margin)
    uint apron;         // the tile's filter margin, pixels on each side
    uint tile_height;   // rows of the tile (without its margin)
    uint pad0;
};

#endif
