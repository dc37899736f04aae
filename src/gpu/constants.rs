// Constants shared by the host and the kernels. build.rs `include!`s this file and hands every
// entry of `SHADER_DEFINES` to shaderc as a macro, so no number is written twice.

/// Invocations per workgroup of the ray kernels, unless a renderer asks for another size: the
/// kernels take it as specialization constant [`SPEC_WORKGROUP_SIZE`], this being its default.
pub const WORKGROUP_SIZE: u32 = 64;
/// Specialization-constant id of the ray kernels' workgroup size.
pub const SPEC_WORKGROUP_SIZE: u32 = 0;
/// Specialization-constant id of the set of geometry arrays the kernels reach by device address
/// (a `GEOMETRY_ARRAY_*` bit each); the others are read through their bindings.
pub const SPEC_ADDRESSED_ARRAYS: u32 = 1;
/// Specialization-constant id of `shade` and `shadow_test`'s workgroup tallies (a bool): count
/// statistics and reserve queue slots per workgroup instead of per event.
pub const SPEC_WORKGROUP_TALLIES: u32 = 2;
/// Specialization-constant id of the kinds of analytic object the scene holds (bit `1 << code`
/// of each `OBJECT_*` present, and [`SCENE_KINDS_TRANSFORMED`]): the driver drops the code of
/// the kinds a scene lacks, which SIMD implementations would otherwise run under a mask.
pub const SPEC_SCENE_KINDS: u32 = 3;
/// Specialization-constant id of the most blob leaves one CSG of the scene has (at least 1): how
/// many next crossings of blob leaves each ray keeps in the CSG sweep (glsl/common/csg.glsl).
pub const SPEC_CSG_BLOB_LEAVES: u32 = 4;
/// Specialization-constant id of the kinds of analytic object that some object of the scene
/// carries a transform of (an instance record; bit `1 << code` of each such `OBJECT_*`): the
/// instance code of the other kinds compiles away where the kernels know a kind, as a CSG's
/// sweep does for each of its leaves' kinds.
pub const SPEC_TRANSFORMED_KINDS: u32 = 7;
/// Leaves of one top-level CSG, after flattening (a bounded quadric is two: its quadric and its
/// bounding box): the CSG sweep keeps one bit of inside state per leaf in a 32-bit word.
pub const CSG_MAX_LEAVES: u32 = 32;
/// Leaves of a CSG up to which the kernels evaluate it from its truth table (2^n bits, in the
/// two spare words of its record) instead of running its postfix program over its leaves.
pub const CSG_TABLE_LEAVES: u32 = 6;
/// Specialization-constant id of the acceleration structures of the two levels: the top
/// level's `ACCEL_*` code in bits 0..4, the meshes' in bits [`ACCEL_MESH_SHIFT`]..+4. Only the
/// walks in use are compiled (glsl/common/accel.glsl).
pub const SPEC_ACCELS: u32 = 5;
/// Specialization-constant id of the set of geometry and scene arrays the kernels read through
/// uniform texel buffers (a `GEOMETRY_ARRAY_*` or `SCENE_ARRAY_*` bit each). A bit here wins over
/// the same bit in [`SPEC_ADDRESSED_ARRAYS`].
pub const SPEC_TEXEL_ARRAYS: u32 = 6;
/// Where the meshes' `ACCEL_*` code starts in [`SPEC_ACCELS`].
pub const ACCEL_MESH_SHIFT: u32 = 4;
/// The acceleration structures (`crate::accel::AccelKind`): the uniform grid, the BVH, the
/// kd-tree, the octree, the 4-wide BVH.
pub const ACCEL_GRID: u32 = 0;
pub const ACCEL_BVH: u32 = 1;
pub const ACCEL_KDTREE: u32 = 2;
pub const ACCEL_OCTREE: u32 = 3;
pub const ACCEL_BVH4: u32 = 4;
pub const ACCEL_BVH8: u32 = 5;
/// Entries of the BVH walk's stack: the deepest level the builder makes
/// (`crate::accel::bvh::MAX_DEPTH`).
pub const BVH_STACK_SIZE: u32 = 32;
/// Entries of the wide BVH walks' stack (`crate::accel::wide::STACK_SIZE`, both widths): at
/// least [`BVH_STACK_SIZE`], so that the collapse can always fall back to binary nodes
/// (src/accel/wide/collapse.rs), and 16 more for the pushes of full nodes.
pub const BVH4_STACK_SIZE: u32 = 48;
/// The BVH slab test's rounding margin (Ize, "Robust BVH Ray Traversal", JCGT 2(2), 2013):
/// each slab distance `(bound − o) · (1/d)` takes three roundings, so entry distances are
/// scaled towards −∞ and exit distances towards +∞ by `2γ₃`, γ₃ = 3u / (1 − 3u), u = 2⁻²⁴.
/// These are the two factors: a positive distance is multiplied by `BVH_SLACK_LOW` to move it
/// down and by `BVH_SLACK_HIGH` to move it up, and a negative one the other way round.
pub const BVH_SLACK_LOW: f32 = 1.0 - BVH_SLAB_SLACK;
pub const BVH_SLACK_HIGH: f32 = 1.0 + BVH_SLAB_SLACK;
const BVH_SLAB_SLACK: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);
/// Along an axis whose direction component is smaller than this in magnitude, a BVH walk takes
/// the ray as not moving (inside that slab for all t or for none): no slab distance is then
/// `0 · ∞ = NaN` (GLSL leaves `min` and `max` of a NaN undefined), and the ray moves less than
/// `1e-30 · t` along that axis anyway.
pub const BVH_MIN_DIRECTION: f32 = 1e-30;
/// The 4-wide BVH walk's pad on a slab distance, relative to the node's `|base| + 255 · |step|`
/// (glsl/common/bvh4_walk.glsl): a plane's distance `fl(fl(q · step) + fl(base ∓ pad))` from
/// `base = fl(fl(p − o) · fl(1/d))` and `step = fl(s · fl(1/d))` is within about
/// `6u · (|base| + 255 · |step|)` of the real `(p + q·s − o) / d`, u = 2⁻²⁴; the pad is 16u
/// of it, so that a near distance is never above its real value nor a far one below.
pub const BVH4_PAD: f32 = 16.0 * f32::EPSILON * 0.5;
/// Along an axis whose direction component is smaller than this in magnitude, the 4-wide BVH
/// walk enters slabs as if the ray moved at this speed (its sign kept), which is no later than
/// it truly does, and leaves them at +∞ unless it is past them. Every distance stays finite for
/// coordinates within ±10¹⁸ (`|p − o| · 10²⁰` and a node's `scale · 10²⁰` below f32's range).
/// A ray that slow along every axis (an unnormalised direction shorter than 10⁻²⁰) is walked
/// correctly but culls little.
pub const BVH4_MIN_DIRECTION: f32 = 1e-20;
/// The bit of [`SPEC_SCENE_KINDS`] set when some analytic object carries a transform.
pub const SCENE_KINDS_TRANSFORMED: u32 = 1 << 31;
/// The bit of [`SPEC_SCENE_KINDS`] set when some object moves over the shutter (motion blur):
/// without it the kernels' time code compiles away.
pub const SCENE_KINDS_MOVING: u32 = 1 << 30;
/// The bits of [`SPEC_SCENE_KINDS`] for the effects a frame uses, so that the code of those it
/// does not use is compiled away: some light is an area light; some material is rough; fog;
/// a lens (aperture > 0); random sub-pixel positions (jittered or random sampler); a filter
/// other than the box.
pub const SCENE_KINDS_AREA_LIGHTS: u32 = 1 << 29;
pub const SCENE_KINDS_ROUGH: u32 = 1 << 28;
pub const SCENE_KINDS_FOG: u32 = 1 << 27;
pub const SCENE_KINDS_LENS: u32 = 1 << 26;
pub const SCENE_KINDS_JITTER: u32 = 1 << 25;
pub const SCENE_KINDS_FILTER: u32 = 1 << 24;
/// The adaptive sampler.
pub const SCENE_KINDS_ADAPTIVE: u32 = 1 << 23;
/// The film gathers each pixel's samples over a filter: any filter but the box of radius at
/// least 0.5 that stays within the pixel (without it, each pixel adds its own samples).
pub const SCENE_KINDS_GATHER: u32 = 1 << 22;
/// The scene has lights: without them `shade` has no light loop and makes no shadow rays.
pub const SCENE_KINDS_LIGHTS: u32 = 1 << 21;
/// Some material reflects (kr > 0): without it `shade` has no reflected-ray code. (At
/// max_depth 0 the code stays: it counts the rays cut by depth.)
pub const SCENE_KINDS_REFLECTIONS: u32 = 1 << 20;
/// Some material transmits (kt > 0): without it `shade` has no refraction code.
pub const SCENE_KINDS_TRANSMISSIONS: u32 = 1 << 19;
/// Some object of the top level is crossed whole (shapes.glsl's `object_crossings`): an
/// analytic kind other than the plane (tested apart), the CSG and the blob (swept). Without it
/// the queries have no such test; a CSG's leaves of those kinds are crossed by its sweep.
pub const SCENE_KINDS_CROSSED: u32 = 1 << 18;
/// The scene holds one mesh instance (`SceneGeometry::one_mesh`, whose index is
/// `FrameParams::one_mesh`): the queries walk its mesh first, outside the top level's loop (the
/// mesh's tree bounds it), and the top level's walk passes over it; where the top level holds
/// nothing else, it is not walked. On SIMD implementations a mesh walk inside the top level's
/// loop costs much more than on its own.
pub const SCENE_KINDS_ONE_MESH: u32 = 1 << 17;
/// Ray-tree levels a frame can hold: bounce 0 (camera rays) to `MAX_BOUNCES - 1`.
pub const MAX_BOUNCES: u32 = 17;
/// Waves whose statistics one submission keeps apart (for per-wave overflow handling).
pub const MAX_WAVES_PER_SUBMIT: u32 = 32;
/// Film channels per pixel (linear RGB), each one 32-bit word.
pub const FILM_CHANNELS: u32 = 3;
/// Film bytes per pixel.
pub const FILM_BYTES_PER_PIXEL: u64 = FILM_CHANNELS as u64 * 4;
/// Fixed-point film: a channel value `v` is stored as `round(v * FILM_FIXED_SCALE)`.
pub const FILM_FIXED_SCALE: u32 = 65536;
/// "No limit" for ray distances: finite, so kernels' arithmetic on it stays well defined.
pub const T_INFINITY: f32 = 3.0e38;
/// Largest contribution one ray adds to one channel of the fixed-point film.
pub const FILM_FIXED_MAX_CONTRIBUTION: u32 = 4096;

/// Deepest level of a kd-tree leaf (the root is level 0), and so the number of entries of the
/// kd-tree walk's fixed stack (`crate::accel::kdtree`, glsl/common/kdtree_walk.glsl).
pub const KDTREE_MAX_DEPTH: u32 = 32;
/// Deepest level of an octree leaf, and so the number of frames of the octree walk's fixed
/// stack (`crate::accel::octree`, glsl/common/octree_walk.glsl).
pub const OCTREE_MAX_DEPTH: u32 = 10;
/// `KdNode::flags` (`crate::accel::kdtree`): the axis bits of a leaf, and the flags of an
/// interior node's empty children below and above its plane.
pub const KDTREE_LEAF: u32 = 3;
pub const KDTREE_BELOW_EMPTY: u32 = 4;
pub const KDTREE_ABOVE_EMPTY: u32 = 8;
/// `OctreeNode::flags` (`crate::accel::octree`): the bit of a leaf.
pub const OCTREE_LEAF: u32 = 1 << 31;
/// The kd-tree and octree walks take a ray whose direction has a component below `2^-e` in
/// magnitude, zero included, as parallel to that axis's planes, with `e` this exponent, so that
/// every reciprocal they compute is finite (`crate::accel::kdtree::walk`).
pub const TREE_WALK_DIRECTION_EXPONENT: u32 = 64;

pub const OBJECT_SPHERE: u32 = 0;
pub const OBJECT_PLANE: u32 = 1;
pub const OBJECT_TRIANGLE: u32 = 2;
pub const OBJECT_MESH: u32 = 3;
pub const OBJECT_BOX: u32 = 4;
pub const OBJECT_DISK: u32 = 5;
pub const OBJECT_CYLINDER: u32 = 6;
pub const OBJECT_CONE: u32 = 7;
pub const OBJECT_TORUS: u32 = 8;
pub const OBJECT_QUADRIC: u32 = 9;
pub const OBJECT_CSG: u32 = 10;
pub const OBJECT_BLOB: u32 = 11;
/// Number of `OBJECT_*` codes: 0 to `OBJECT_KIND_COUNT - 1`.
pub const OBJECT_KIND_COUNT: u32 = 12;
// A CSG's record holds the mask of its leaves of each kind in b, c and d, four kinds each.
const _: () = assert!(OBJECT_KIND_COUNT <= 12);
/// `GpuObject::instance` of an object whose parameters are in world space.
pub const NO_INSTANCE: u32 = 0xffff_ffff;

/// The geometry and acceleration arrays, one bit each in [`SPEC_ADDRESSED_ARRAYS`].
pub const GEOMETRY_ARRAY_POSITIONS: u32 = 1;
pub const GEOMETRY_ARRAY_NORMALS: u32 = 2;
pub const GEOMETRY_ARRAY_TRIANGLES: u32 = 4;
pub const GEOMETRY_ARRAY_CELLS: u32 = 8;
pub const GEOMETRY_ARRAY_REFERENCES: u32 = 16;
pub const GEOMETRY_ARRAY_NODES: u32 = 32;
/// The scene arrays that may be read through texel buffers: their bits in
/// [`SPEC_TEXEL_ARRAYS`], beside the `GEOMETRY_ARRAY_*` bits.
pub const SCENE_ARRAY_OBJECTS: u32 = 64;
pub const SCENE_ARRAY_MATERIALS: u32 = 128;
pub const SCENE_ARRAY_LIGHTS: u32 = 256;
pub const SCENE_ARRAY_MESHES: u32 = 512;
pub const SCENE_ARRAY_INSTANCES: u32 = 1024;
/// The bit of [`SPEC_TEXEL_ARRAYS`] that reads the ray, hit and shadow queues, the sample film
/// and the accumulation through texel views (they are written through their storage
/// bindings).
pub const TEXEL_QUEUES: u32 = 2048;
/// Bytes of one element of each scene array (`GpuObject`, `GpuMaterial`, `GpuLight`,
/// `GpuMesh`, `GpuInstance`): the kernels read them from texel buffers in 16-byte words.
pub const GPU_OBJECT_BYTES: u32 = 80;
pub const GPU_MATERIAL_BYTES: u32 = 96;
pub const GPU_LIGHT_BYTES: u32 = 96;
pub const GPU_MESH_BYTES: u32 = 160;
pub const GPU_INSTANCE_BYTES: u32 = 112;
/// Every `GEOMETRY_ARRAY_*` bit.
pub const GEOMETRY_ARRAYS_ALL: u32 = GEOMETRY_ARRAY_POSITIONS
    | GEOMETRY_ARRAY_NORMALS
    | GEOMETRY_ARRAY_TRIANGLES
    | GEOMETRY_ARRAY_CELLS
    | GEOMETRY_ARRAY_REFERENCES
    | GEOMETRY_ARRAY_NODES;

pub const SHADOWS_FILTERED: u32 = 0;
pub const SHADOWS_OPAQUE: u32 = 1;

pub const OUTPUT_SRGB: u32 = 0;
pub const OUTPUT_LINEAR: u32 = 1;

/// Samplers (`FrameParams::sampling.z`): where a pixel's samples lie.
pub const SAMPLER_GRID: u32 = 0;
pub const SAMPLER_JITTERED: u32 = 1;
pub const SAMPLER_RANDOM: u32 = 2;
pub const SAMPLER_ADAPTIVE: u32 = 3;
/// Reconstruction filters (`FrameParams::sampling.w`).
pub const FILTER_BOX: u32 = 0;
pub const FILTER_TENT: u32 = 1;
pub const FILTER_GAUSSIAN: u32 = 2;
pub const FILTER_MITCHELL: u32 = 3;

/// Dimensions of the counter-based random numbers (glsl/common/random.glsl, `crate::sampling`):
/// each use of randomness along a path has its own, so no two draw the same numbers.
/// Sub-pixel position of a camera sample.
pub const DIM_PIXEL: u32 = 0;
/// Point on the lens (depth of field).
pub const DIM_LENS: u32 = 1;
/// Time within the shutter (motion blur); drawn at bounce 0 and shared by the whole path.
pub const DIM_TIME: u32 = 2;
/// Direction in a rough reflection's lobe.
pub const DIM_REFLECTION: u32 = 3;
/// Direction in a rough transmission's lobe.
pub const DIM_TRANSMISSION: u32 = 4;
/// First dimension of area-light samples: light `l`'s shadow sample `k` uses
/// `DIM_LIGHT + l * MAX_LIGHT_SAMPLES + k`.
pub const DIM_LIGHT: u32 = 16;
/// Deepest adaptive subdivision: 2^depth × 2^depth squares per pixel.
pub const MAX_AA_DEPTH: u32 = 3;
/// Most shadow rays one area light casts per shading sample.
pub const MAX_LIGHT_SAMPLES: u32 = 256;
/// Lights whose samples draw dimensions of their own: a dimension is 16 bits of the random
/// key, so light `l` must have `DIM_LIGHT + (l + 1) * MAX_LIGHT_SAMPLES <= 1 << 16`.
pub const MAX_AREA_LIGHT_INDEX: u32 =
    (1 << 16) / MAX_LIGHT_SAMPLES - DIM_LIGHT.div_ceil(MAX_LIGHT_SAMPLES) - 1;

/// Light shapes (`GpuLight::shape`).
pub const LIGHT_POINT: u32 = 0;
pub const LIGHT_RECTANGLE: u32 = 1;
pub const LIGHT_DISK: u32 = 2;
pub const LIGHT_SPHERE: u32 = 3;

/// Bits of `FrameParams::effects.x`: which distribution effects the scene uses, so the kernels
/// skip the others with a branch that is uniform across the whole frame.
/// Some material has a reflection or transmission roughness above 0.
pub const EFFECT_ROUGH: u32 = 1;
/// The scene has fog.
pub const EFFECT_FOG: u32 = 2;

pub const BINDING_FRAME: u32 = 0;
pub const BINDING_OBJECTS: u32 = 1;
pub const BINDING_MATERIALS: u32 = 2;
pub const BINDING_LIGHTS: u32 = 3;
pub const BINDING_RAYS_IN: u32 = 4;
pub const BINDING_RAYS_OUT: u32 = 5;
pub const BINDING_HITS: u32 = 6;
pub const BINDING_SHADOW_RAYS: u32 = 7;
pub const BINDING_COUNTERS: u32 = 8;
pub const BINDING_STATS: u32 = 9;
pub const BINDING_FILM: u32 = 10;
pub const BINDING_PIXELS: u32 = 11;
pub const BINDING_PLANES: u32 = 12;
pub const BINDING_MESHES: u32 = 13;
pub const BINDING_INSTANCES: u32 = 14;
pub const BINDING_AOV: u32 = 15;
pub const BINDING_POSITIONS: u32 = 16;
pub const BINDING_NORMALS: u32 = 17;
pub const BINDING_TRIANGLES: u32 = 18;
pub const BINDING_CELLS: u32 = 19;
pub const BINDING_REFERENCES: u32 = 20;
pub const BINDING_ACCUM: u32 = 21;
pub const BINDING_AOV_TOTAL: u32 = 22;
/// The tree nodes of every BVH (16-byte words, two per node).
pub const BINDING_NODES: u32 = 23;
/// The geometry arrays again, in `GEOMETRY_ARRAY_*` order, as uniform texel buffers: each is
/// bound here too (up to maxTexelBufferElements texels), and read here where its
/// [`SPEC_TEXEL_ARRAYS`] bit is set.
pub const BINDING_TEXEL_POSITIONS: u32 = 24;
pub const BINDING_TEXEL_NORMALS: u32 = 25;
pub const BINDING_TEXEL_TRIANGLES: u32 = 26;
pub const BINDING_TEXEL_CELLS: u32 = 27;
pub const BINDING_TEXEL_REFERENCES: u32 = 28;
pub const BINDING_TEXEL_NODES: u32 = 29;
/// The scene's objects, materials, lights, meshes and instances again, as uniform texel
/// buffers of 16-byte words, read there where their `SCENE_ARRAY_*` bit of
/// [`SPEC_TEXEL_ARRAYS`] is set.
pub const BINDING_TEXEL_OBJECTS: u32 = 30;
pub const BINDING_TEXEL_MATERIALS: u32 = 31;
pub const BINDING_TEXEL_LIGHTS: u32 = 32;
pub const BINDING_TEXEL_MESHES: u32 = 33;
pub const BINDING_TEXEL_INSTANCES: u32 = 34;
/// The queues the ray kernels read, again as uniform texel buffers, read there where the
/// [`TEXEL_QUEUES`] bit of [`SPEC_TEXEL_ARRAYS`] is set: the bounce's ray queue (16-byte
/// texels, three per `RayItem`; swapped with the other queue like RAYS_IN), the hits (8-byte
/// texels, three per `HitItem`) and the shadow queue (16-byte texels, three per `ShadowRay`).
pub const BINDING_TEXEL_RAYS_IN: u32 = 35;
pub const BINDING_TEXEL_HITS: u32 = 36;
pub const BINDING_TEXEL_SHADOW_RAYS: u32 = 37;
/// The sample film (4-byte texels, [`FILM_CHANNELS`] per slot) and the tile's accumulation
/// (16-byte texels, one per pixel) as uniform texel buffers, read there by the film stages
/// where the [`TEXEL_QUEUES`] bit is set (written through their storage bindings).
pub const BINDING_TEXEL_FILM: u32 = 38;
pub const BINDING_TEXEL_ACCUM: u32 = 39;
/// Number of bindings in the one descriptor set layout all kernels share.
pub const BINDING_COUNT: u32 = 40;
/// The uniform texel buffers of the layout: the bindings from [`BINDING_TEXEL_POSITIONS`] on.
pub const TEXEL_BINDINGS: u32 = BINDING_COUNT - BINDING_TEXEL_POSITIONS;

/// Triangles each ray of the triangle rungs of `luch bench --suite kernels` tests (and whose
/// loads the geometry-loads rung makes).
pub const BENCH_TRIANGLES: u32 = 8;
/// Boxes each ray of the slab rung tests: four BVH nodes' box pairs.
pub const BENCH_BOXES: u32 = 8;
/// The bench data of the kernels suite (src/bench/kernel_data.rs, glsl/common/bench.glsl) holds
/// boxes in this many vec4 each (min, max): the mesh's, then each triangle's ...
pub const BENCH_BOX_VEC4S: u32 = 2;
/// ... then, in an array of its own, each triangle's vertices in this many vec4 (a vertex
/// triplet), and then in a third array the rows of its Woop transform in as many.
pub const BENCH_TRIANGLE_VEC4S: u32 = 3;

/// Every constant above, as the macros the kernels see.
pub const SHADER_DEFINES: &[(&str, u32)] = &[
    ("WORKGROUP_SIZE", WORKGROUP_SIZE),
    ("SPEC_WORKGROUP_SIZE", SPEC_WORKGROUP_SIZE),
    ("SPEC_ADDRESSED_ARRAYS", SPEC_ADDRESSED_ARRAYS),
    ("SPEC_WORKGROUP_TALLIES", SPEC_WORKGROUP_TALLIES),
    ("SPEC_SCENE_KINDS", SPEC_SCENE_KINDS),
    ("SPEC_CSG_BLOB_LEAVES", SPEC_CSG_BLOB_LEAVES),
    ("SPEC_TRANSFORMED_KINDS", SPEC_TRANSFORMED_KINDS),
    ("CSG_MAX_LEAVES", CSG_MAX_LEAVES),
    ("CSG_TABLE_LEAVES", CSG_TABLE_LEAVES),
    ("SPEC_ACCELS", SPEC_ACCELS),
    ("SPEC_TEXEL_ARRAYS", SPEC_TEXEL_ARRAYS),
    ("ACCEL_MESH_SHIFT", ACCEL_MESH_SHIFT),
    ("ACCEL_GRID", ACCEL_GRID),
    ("ACCEL_BVH", ACCEL_BVH),
    ("ACCEL_KDTREE", ACCEL_KDTREE),
    ("ACCEL_OCTREE", ACCEL_OCTREE),
    ("ACCEL_BVH4", ACCEL_BVH4),
    ("ACCEL_BVH8", ACCEL_BVH8),
    ("BVH_STACK_SIZE", BVH_STACK_SIZE),
    ("BVH4_STACK_SIZE", BVH4_STACK_SIZE),
    ("SCENE_KINDS_TRANSFORMED", SCENE_KINDS_TRANSFORMED),
    ("SCENE_KINDS_MOVING", SCENE_KINDS_MOVING),
    ("SCENE_KINDS_AREA_LIGHTS", SCENE_KINDS_AREA_LIGHTS),
    ("SCENE_KINDS_ROUGH", SCENE_KINDS_ROUGH),
    ("SCENE_KINDS_FOG", SCENE_KINDS_FOG),
    ("SCENE_KINDS_LENS", SCENE_KINDS_LENS),
    ("SCENE_KINDS_JITTER", SCENE_KINDS_JITTER),
    ("SCENE_KINDS_FILTER", SCENE_KINDS_FILTER),
    ("SCENE_KINDS_ADAPTIVE", SCENE_KINDS_ADAPTIVE),
    ("SCENE_KINDS_GATHER", SCENE_KINDS_GATHER),
    ("SCENE_KINDS_LIGHTS", SCENE_KINDS_LIGHTS),
    ("SCENE_KINDS_REFLECTIONS", SCENE_KINDS_REFLECTIONS),
    ("SCENE_KINDS_TRANSMISSIONS", SCENE_KINDS_TRANSMISSIONS),
    ("SCENE_KINDS_CROSSED", SCENE_KINDS_CROSSED),
    ("SCENE_KINDS_ONE_MESH", SCENE_KINDS_ONE_MESH),
    ("GEOMETRY_ARRAY_POSITIONS", GEOMETRY_ARRAY_POSITIONS),
    ("GEOMETRY_ARRAY_NORMALS", GEOMETRY_ARRAY_NORMALS),
    ("GEOMETRY_ARRAY_TRIANGLES", GEOMETRY_ARRAY_TRIANGLES),
    ("GEOMETRY_ARRAY_CELLS", GEOMETRY_ARRAY_CELLS),
    ("GEOMETRY_ARRAY_REFERENCES", GEOMETRY_ARRAY_REFERENCES),
    ("GEOMETRY_ARRAY_NODES", GEOMETRY_ARRAY_NODES),
    ("MAX_BOUNCES", MAX_BOUNCES),
    ("MAX_WAVES_PER_SUBMIT", MAX_WAVES_PER_SUBMIT),
    ("FILM_CHANNELS", FILM_CHANNELS),
    ("FILM_FIXED_SCALE", FILM_FIXED_SCALE),
    ("FILM_FIXED_MAX_CONTRIBUTION", FILM_FIXED_MAX_CONTRIBUTION),
    ("KDTREE_MAX_DEPTH", KDTREE_MAX_DEPTH),
    ("OCTREE_MAX_DEPTH", OCTREE_MAX_DEPTH),
    ("KDTREE_LEAF", KDTREE_LEAF),
    ("KDTREE_BELOW_EMPTY", KDTREE_BELOW_EMPTY),
    ("KDTREE_ABOVE_EMPTY", KDTREE_ABOVE_EMPTY),
    ("OCTREE_LEAF", OCTREE_LEAF),
    ("TREE_WALK_DIRECTION_EXPONENT", TREE_WALK_DIRECTION_EXPONENT),
    ("OBJECT_SPHERE", OBJECT_SPHERE),
    ("OBJECT_PLANE", OBJECT_PLANE),
    ("OBJECT_TRIANGLE", OBJECT_TRIANGLE),
    ("OBJECT_MESH", OBJECT_MESH),
    ("OBJECT_BOX", OBJECT_BOX),
    ("OBJECT_DISK", OBJECT_DISK),
    ("OBJECT_CYLINDER", OBJECT_CYLINDER),
    ("OBJECT_CONE", OBJECT_CONE),
    ("OBJECT_TORUS", OBJECT_TORUS),
    ("OBJECT_QUADRIC", OBJECT_QUADRIC),
    ("OBJECT_CSG", OBJECT_CSG),
    ("OBJECT_BLOB", OBJECT_BLOB),
    ("NO_INSTANCE", NO_INSTANCE),
    ("OBJECT_KIND_COUNT", OBJECT_KIND_COUNT),
    ("SHADOWS_FILTERED", SHADOWS_FILTERED),
    ("SHADOWS_OPAQUE", SHADOWS_OPAQUE),
    ("SAMPLER_GRID", SAMPLER_GRID),
    ("SAMPLER_JITTERED", SAMPLER_JITTERED),
    ("SAMPLER_RANDOM", SAMPLER_RANDOM),
    ("SAMPLER_ADAPTIVE", SAMPLER_ADAPTIVE),
    ("FILTER_BOX", FILTER_BOX),
    ("FILTER_TENT", FILTER_TENT),
    ("FILTER_GAUSSIAN", FILTER_GAUSSIAN),
    ("FILTER_MITCHELL", FILTER_MITCHELL),
    ("DIM_PIXEL", DIM_PIXEL),
    ("DIM_LENS", DIM_LENS),
    ("DIM_TIME", DIM_TIME),
    ("DIM_REFLECTION", DIM_REFLECTION),
    ("DIM_TRANSMISSION", DIM_TRANSMISSION),
    ("DIM_LIGHT", DIM_LIGHT),
    ("MAX_LIGHT_SAMPLES", MAX_LIGHT_SAMPLES),
    ("MAX_AA_DEPTH", MAX_AA_DEPTH),
    ("LIGHT_POINT", LIGHT_POINT),
    ("LIGHT_RECTANGLE", LIGHT_RECTANGLE),
    ("LIGHT_DISK", LIGHT_DISK),
    ("LIGHT_SPHERE", LIGHT_SPHERE),
    ("EFFECT_ROUGH", EFFECT_ROUGH),
    ("EFFECT_FOG", EFFECT_FOG),
    ("OUTPUT_SRGB", OUTPUT_SRGB),
    ("OUTPUT_LINEAR", OUTPUT_LINEAR),
    ("BINDING_FRAME", BINDING_FRAME),
    ("BINDING_OBJECTS", BINDING_OBJECTS),
    ("BINDING_MATERIALS", BINDING_MATERIALS),
    ("BINDING_LIGHTS", BINDING_LIGHTS),
    ("BINDING_RAYS_IN", BINDING_RAYS_IN),
    ("BINDING_RAYS_OUT", BINDING_RAYS_OUT),
    ("BINDING_HITS", BINDING_HITS),
    ("BINDING_SHADOW_RAYS", BINDING_SHADOW_RAYS),
    ("BINDING_COUNTERS", BINDING_COUNTERS),
    ("BINDING_STATS", BINDING_STATS),
    ("BINDING_FILM", BINDING_FILM),
    ("BINDING_PIXELS", BINDING_PIXELS),
    ("BINDING_PLANES", BINDING_PLANES),
    ("BINDING_MESHES", BINDING_MESHES),
    ("BINDING_INSTANCES", BINDING_INSTANCES),
    ("BINDING_AOV", BINDING_AOV),
    ("BINDING_POSITIONS", BINDING_POSITIONS),
    ("BINDING_NORMALS", BINDING_NORMALS),
    ("BINDING_TRIANGLES", BINDING_TRIANGLES),
    ("BINDING_CELLS", BINDING_CELLS),
    ("BINDING_REFERENCES", BINDING_REFERENCES),
    ("BINDING_ACCUM", BINDING_ACCUM),
    ("BINDING_AOV_TOTAL", BINDING_AOV_TOTAL),
    ("BINDING_NODES", BINDING_NODES),
    ("BINDING_TEXEL_POSITIONS", BINDING_TEXEL_POSITIONS),
    ("BINDING_TEXEL_NORMALS", BINDING_TEXEL_NORMALS),
    ("BINDING_TEXEL_TRIANGLES", BINDING_TEXEL_TRIANGLES),
    ("BINDING_TEXEL_CELLS", BINDING_TEXEL_CELLS),
    ("BINDING_TEXEL_REFERENCES", BINDING_TEXEL_REFERENCES),
    ("BINDING_TEXEL_NODES", BINDING_TEXEL_NODES),
    ("BINDING_TEXEL_OBJECTS", BINDING_TEXEL_OBJECTS),
    ("BINDING_TEXEL_MATERIALS", BINDING_TEXEL_MATERIALS),
    ("BINDING_TEXEL_LIGHTS", BINDING_TEXEL_LIGHTS),
    ("BINDING_TEXEL_MESHES", BINDING_TEXEL_MESHES),
    ("BINDING_TEXEL_INSTANCES", BINDING_TEXEL_INSTANCES),
    ("BINDING_TEXEL_RAYS_IN", BINDING_TEXEL_RAYS_IN),
    ("BINDING_TEXEL_HITS", BINDING_TEXEL_HITS),
    ("BINDING_TEXEL_SHADOW_RAYS", BINDING_TEXEL_SHADOW_RAYS),
    ("BINDING_TEXEL_FILM", BINDING_TEXEL_FILM),
    ("BINDING_TEXEL_ACCUM", BINDING_TEXEL_ACCUM),
    ("TEXEL_QUEUES", TEXEL_QUEUES),
    ("SCENE_ARRAY_OBJECTS", SCENE_ARRAY_OBJECTS),
    ("SCENE_ARRAY_MATERIALS", SCENE_ARRAY_MATERIALS),
    ("SCENE_ARRAY_LIGHTS", SCENE_ARRAY_LIGHTS),
    ("SCENE_ARRAY_MESHES", SCENE_ARRAY_MESHES),
    ("SCENE_ARRAY_INSTANCES", SCENE_ARRAY_INSTANCES),
    ("GPU_OBJECT_BYTES", GPU_OBJECT_BYTES),
    ("GPU_MATERIAL_BYTES", GPU_MATERIAL_BYTES),
    ("GPU_LIGHT_BYTES", GPU_LIGHT_BYTES),
    ("GPU_MESH_BYTES", GPU_MESH_BYTES),
    ("GPU_INSTANCE_BYTES", GPU_INSTANCE_BYTES),
    ("BENCH_TRIANGLES", BENCH_TRIANGLES),
    ("BENCH_BOXES", BENCH_BOXES),
    ("BENCH_BOX_VEC4S", BENCH_BOX_VEC4S),
    ("BENCH_TRIANGLE_VEC4S", BENCH_TRIANGLE_VEC4S),
];

/// The float constants, as the macros the kernels see (written in full precision).
pub const SHADER_FLOAT_DEFINES: &[(&str, f32)] = &[
    ("T_INFINITY", T_INFINITY),
    ("BVH_SLACK_LOW", BVH_SLACK_LOW),
    ("BVH_SLACK_HIGH", BVH_SLACK_HIGH),
    ("BVH_MIN_DIRECTION", BVH_MIN_DIRECTION),
    ("BVH4_PAD", BVH4_PAD),
    ("BVH4_MIN_DIRECTION", BVH4_MIN_DIRECTION),
];

/// One compiled kernel: (stage name, SPIR-V name suffix, variant macros).
pub type KernelBuild = (
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
);

/// Every kernel: (stage name = its .comp file under glsl/, SPIR-V name suffix, variant macros).
/// A variant's SPIR-V is
/// named `<stage><suffix>.spv`; the film-touching stages come with and without float atomics,
/// and the stages that record AOVs (costs, first-hit surfaces) come with and without them.
pub const KERNEL_BUILDS: &[KernelBuild] = &[
    ("camera_rays", "", &[]),
    ("adaptive_rays", "", &[("FILM_FLOAT_ATOMICS", "0")]),
    (
        "adaptive_rays",
        "_float_film",
        &[("FILM_FLOAT_ATOMICS", "1")],
    ),
    ("prepare_bounce", "", &[]),
    ("closest_hit", "", &[]),
    ("closest_hit", "_aov", &[("AOV", "1")]),
    ("any_hit", "", &[]),
    ("shade", "", &[("FILM_FLOAT_ATOMICS", "0")]),
    ("shade", "_float_film", &[("FILM_FLOAT_ATOMICS", "1")]),
    (
        "shade",
        "_aov",
        &[("FILM_FLOAT_ATOMICS", "0"), ("AOV", "1")],
    ),
    (
        "shade",
        "_float_film_aov",
        &[("FILM_FLOAT_ATOMICS", "1"), ("AOV", "1")],
    ),
    ("prepare_shadows", "", &[]),
    ("shadow_test", "", &[("FILM_FLOAT_ATOMICS", "0")]),
    ("shadow_test", "_float_film", &[("FILM_FLOAT_ATOMICS", "1")]),
    (
        "shadow_test",
        "_aov",
        &[("FILM_FLOAT_ATOMICS", "0"), ("AOV", "1")],
    ),
    (
        "shadow_test",
        "_float_film_aov",
        &[("FILM_FLOAT_ATOMICS", "1"), ("AOV", "1")],
    ),
    ("accumulate_film", "", &[("FILM_FLOAT_ATOMICS", "0")]),
    (
        "accumulate_film",
        "_float_film",
        &[("FILM_FLOAT_ATOMICS", "1")],
    ),
    (
        "accumulate_film",
        "_aov",
        &[("FILM_FLOAT_ATOMICS", "0"), ("AOV", "1")],
    ),
    (
        "accumulate_film",
        "_float_film_aov",
        &[("FILM_FLOAT_ATOMICS", "1"), ("AOV", "1")],
    ),
    ("resolve_film", "", &[]),
    // The rungs of `luch bench --suite kernels` that no wavefront stage runs.
    ("bench_empty", "", &[]),
    ("bench_rays", "", &[]),
    ("bench_geometry_loads", "", &[]),
    ("bench_grid_walk", "", &[]),
    ("bench_grid_walk", "_dda", &[("DDA_ONLY", "1")]),
    ("bench_slabs", "", &[]),
    ("bench_slabs", "_one", &[("SLAB_BOXES", "1")]),
    (
        "bench_slabs",
        "_bounds",
        &[("SLAB_BOXES", "1"), ("SLAB_MESH_BOUNDS", "1")],
    ),
    ("bench_triangles", "", &[("TRIANGLE_LAYOUT", "0")]),
    ("bench_triangles", "_triplets", &[("TRIANGLE_LAYOUT", "1")]),
    ("bench_triangles", "_woop", &[("TRIANGLE_LAYOUT", "2")]),
    ("bench_queue_push", "", &[("PLAIN_STORES", "0")]),
    ("bench_queue_push", "_plain", &[("PLAIN_STORES", "1")]),
    (
        "bench_film",
        "",
        &[("FILM_FLOAT_ATOMICS", "0"), ("PLAIN_STORES", "0")],
    ),
    (
        "bench_film",
        "_float",
        &[("FILM_FLOAT_ATOMICS", "1"), ("PLAIN_STORES", "0")],
    ),
    (
        "bench_film",
        "_plain",
        &[("FILM_FLOAT_ATOMICS", "0"), ("PLAIN_STORES", "1")],
    ),
    (
        "shade",
        "_no_stats",
        &[("FILM_FLOAT_ATOMICS", "0"), ("STATISTICS", "0")],
    ),
    (
        "shade",
        "_no_film",
        &[("FILM_FLOAT_ATOMICS", "0"), ("FILM_ADDS", "0")],
    ),
    (
        "shade",
        "_no_queue_atomics",
        &[("FILM_FLOAT_ATOMICS", "0"), ("QUEUE_ATOMICS", "0")],
    ),
    (
        "shade",
        "_no_atomics",
        &[
            ("FILM_FLOAT_ATOMICS", "0"),
            ("STATISTICS", "0"),
            ("FILM_ADDS", "0"),
            ("QUEUE_ATOMICS", "0"),
        ],
    ),
    (
        "shade",
        "_no_lights",
        &[("FILM_FLOAT_ATOMICS", "0"), ("LIGHT_LOOP", "0")],
    ),
    (
        "shade",
        "_no_spawns",
        &[("FILM_FLOAT_ATOMICS", "0"), ("SPAWNS", "0")],
    ),
];
