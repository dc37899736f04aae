//! GPU structs, mirrored in glsl/common/types.glsl (each GLSL struct names its twin here).
//! Layouts follow std430 (std140 for FrameParams): no vec3 members, only vec4 or vec3 + scalar.
//! tests/gpu_layout.rs checks every size and offset against the compiled SPIR-V.

use bytemuck::{Pod, Zeroable};

/// Per-frame constants (uniform buffer).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct FrameParams {
    /// xyz camera position; w ray offset epsilon in scene units.
    pub camera_origin: [f32; 4],
    /// xyz unit view direction; w tan(half horizontal fov).
    pub camera_forward: [f32; 4],
    /// xyz unit right; w tan(half vertical fov).
    pub camera_right: [f32; 4],
    /// xyz unit up of the image plane.
    pub camera_up: [f32; 4],
    pub background: [f32; 4],
    pub ambient: [f32; 4],
    pub width: u32,
    pub height: u32,
    pub object_count: u32,
    pub light_count: u32,
    pub max_depth: u32,
    pub shadow_mode: u32,
    pub ray_capacity: u32,
    pub shadow_capacity: u32,
    pub min_contribution: f32,
    pub output_encoding: u32,
    pub pixel_count: u32,
    pub plane_count: u32,
    /// The top-level grid over every bounded object (planes are tested apart).
    pub top_grid: GpuGrid,
    /// The top-level tree, when the top level is not a grid (`SPEC_ACCELS`).
    pub top_tree: GpuTree,
    /// Device addresses (lo, hi) of the geometry arrays: mesh vertex positions, vertex normals.
    pub positions_normals_address: [u32; 4],
    /// ... mesh triangles, grid cells.
    pub triangles_cells_address: [u32; 4],
    /// ... grid and tree references, tree nodes.
    pub references_nodes_address: [u32; 4],
    /// x seed, y samples per pixel axis (N of N×N; the depth for the adaptive sampler), z
    /// sampler (`SAMPLER_*`), w filter (`FILTER_*`).
    pub sampling: [u32; 4],
    /// x lens radius (0: pinhole), y focus distance along the view direction, z filter radius
    /// in pixels, w adaptive threshold (linear RGB).
    pub lens_filter: [f32; 4],
    /// x shutter open, y shutter close (times at which objects are interpolated); zw unused.
    pub shutter: [f32; 4],
    /// x the distribution effects the scene uses (`EFFECT_*` bits), y the shadow rays one hit
    /// queues at most (the sum of the lights' samples); zw unused.
    pub effects: [u32; 4],
    /// rgb fog colour; w 1 / fog distance (0: no fog).
    pub fog: [f32; 4],
    /// x fog height falloff h (0: uniform fog); yzw unused.
    pub fog_height: [f32; 4],
    /// x the object that is the scene's one mesh instance (`SCENE_KINDS_ONE_MESH`), else 0;
    /// yzw unused.
    pub one_mesh: [u32; 4],
}

/// A uniform grid: bounds, resolution and where its cells and references start in the shared
/// cell and reference arrays.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuGrid {
    /// xyz; w unused.
    pub min: [f32; 4],
    /// xyz; w unused.
    pub max: [f32; 4],
    /// xyz = (max - min) / resolution; w unused.
    pub cell_size: [f32; 4],
    /// Cells per axis; w = index of the grid's first cell in the cell array.
    pub resolution: [u32; 4],
    /// x = index of the grid's first reference; yzw unused.
    pub reference_base: [u32; 4],
}

/// A tree-shaped acceleration structure (a BVH): its root box, and where its nodes and
/// references start in the shared node and reference arrays. Node and reference indices
/// inside the tree are relative to those starts.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTree {
    /// xyz; w unused.
    pub min: [f32; 4],
    /// xyz; w unused.
    pub max: [f32; 4],
    /// x the first node's 16-byte word in the node array, y the node count (0: an empty
    /// tree), z the first reference, w the tree's depth.
    pub nodes: [u32; 4],
}

/// A triangle mesh stored once: where its vertices, triangles and triangle vertex triplets
/// start, and its acceleration structure (the grid or the tree, as `SPEC_ACCELS` says).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMesh {
    pub grid: GpuGrid,
    pub tree: GpuTree,
    pub vertex_base: u32,
    pub triangle_base: u32,
    /// Index of the mesh's first MTL material in the material array; `u32::MAX` for none.
    pub material_base: u32,
    pub has_normals: u32,
    /// Index in the position array of the first of the mesh's vertex triplets, three
    /// positions per triangle, which the ray queries test
    /// (`render::geometry::append_triplets`).
    pub triplet_base: u32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
}

/// The transform of an object (rows of 3×4 matrices): a mesh instance, or an analytic object
/// whose parameters are given in its own frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuInstance {
    /// M⁻¹: takes world-space rays into object space.
    pub world_to_object: [[f32; 4]; 3],
    /// (M⁻¹)ᵀ (upper 3×3): takes object-space normals to world space.
    pub normal_to_world: [[f32; 4]; 3],
    /// The mesh placed (mesh objects only).
    pub mesh: u32,
    /// Scene object index of this instance.
    pub object: u32,
    /// Whether the mesh's own MTL materials are used (else the object's material).
    pub use_mesh_materials: u32,
    /// A moving object: the index of the record that holds its motion (always the next one),
    /// whose `world_to_object` rows are (v, θ), (c, 0), (axis, 0) of
    /// `shape::motion::motion_rows`; 0 for an object that does not move.
    pub motion: u32,
}

/// One object: its kind (`OBJECT_*`), parameters a..d as its shape unit packs them
/// (src/shape/<kind>.rs), material and transform.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuObject {
    pub a: [f32; 4],
    pub b: [f32; 4],
    pub c: [f32; 4],
    pub d: [f32; 4],
    pub kind: u32,
    pub material: u32,
    /// Index into the instance array: the object's transform ([`NO_INSTANCE`](super::NO_INSTANCE)
    /// for an analytic object given in world space).
    pub instance: u32,
    /// A CSG leaf: the set operations of the CSG's postfix program applied after pushing this
    /// leaf (`shape::csg::Leaf::program`); 0 for every other record.
    pub program: u32,
}

/// A Phong material, packed by fours.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    /// Od, ka
    pub color_ambient: [f32; 4],
    /// Os, kd
    pub specular_color_diffuse: [f32; 4],
    /// Ot, ks
    pub transmission_color_specular: [f32; 4],
    /// Second checker colour, cell size (0 = no checker).
    pub checker_color_size: [f32; 4],
    /// n, kr, kt, ior
    pub shininess_kr_kt_ior: [f32; 4],
    /// Reflection and transmission roughness in [0, 1] (0: perfect mirror, sharp refraction);
    /// zw unused.
    pub roughness: [f32; 4],
}

/// A light: a point, or an area sampled by `samples` shadow rays (glsl/common/lights.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    /// xyz centre; w unused.
    pub position: [f32; 4],
    /// Colour × intensity (Ip) divided by `samples`: each shadow ray's share.
    pub intensity: [f32; 4],
    /// c0, c1, c2.
    pub attenuation: [f32; 4],
    /// Rectangle: the first edge; disk: radius × a unit vector in its plane; w sphere radius.
    pub axis_u: [f32; 4],
    /// Rectangle: the second edge; disk: radius × the unit vector normal × `axis_u`.
    pub axis_v: [f32; 4],
    /// `LIGHT_*`.
    pub shape: u32,
    /// Shadow rays per shading sample (1 for a point light).
    pub samples: u32,
    /// The first `strata_x × strata_y` samples are jittered over that grid of the shape's
    /// parameter square; the rest are uniform over it.
    pub strata_x: u32,
    pub strata_y: u32,
}

/// One ray of a bounce queue.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct RayItem {
    pub origin: [f32; 3],
    pub pixel: u32,
    pub direction: [f32; 3],
    pub depth: u32,
    pub weight: [f32; 3],
    /// Farthest distance searched, in units of `direction`.
    pub tmax: f32,
}

impl RayItem {
    /// A query ray with no distance limit.
    pub fn new(origin: [f32; 3], direction: [f32; 3]) -> RayItem {
        RayItem {
            origin,
            direction,
            tmax: super::T_INFINITY,
            ..Default::default()
        }
    }
}

/// The closest hit of the ray at the same queue index; `t < 0` is a miss.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct HitItem {
    pub t: f32,
    /// Object index; `u32::MAX` for a miss.
    pub object: u32,
    /// Triangle index within a mesh (file order); 0 for other objects.
    pub primitive: u32,
    /// Barycentric coordinates of the triangle's second and third vertices.
    pub u: f32,
    pub v: f32,
    pub pad0: u32,
}

/// A shadow ray with the contribution it adds when its light is visible.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ShadowRay {
    pub origin: [f32; 3],
    pub pixel: u32,
    pub to_light: [f32; 3],
    pub pad0: f32,
    pub contribution: [f32; 3],
    pub pad1: f32,
}

/// Queue sizes and the indirect dispatch arguments made from them.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct QueueCounters {
    pub ray_count: [u32; 2],
    pub shadow_count: u32,
    pub pad0: u32,
    pub ray_dispatch: [u32; 4],
    pub shadow_dispatch: [u32; 4],
}

/// Ray counts of one bounce of one wave.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct BounceStats {
    /// Rays traced at this bounce.
    pub rays: u32,
    pub hits: u32,
    pub misses: u32,
    /// Secondary rays the shading of this bounce asked for.
    pub spawned: u32,
    /// ... of which not traced because the next bounce is past max_depth.
    pub cut_depth: u32,
    /// ... of which not traced because their weight is below min_contribution.
    pub cut_contribution: u32,
    /// ... of which lost because the next ray queue was full.
    pub dropped: u32,
    pub shadow_rays: u32,
    pub shadow_unoccluded: u32,
    /// Shadow rays lost because the shadow queue was full.
    pub shadow_dropped: u32,
    /// Primitive tests by `OBJECT_*` code (mesh triangles under `OBJECT_MESH`) of the rays and
    /// shadow rays of this bounce; counted only by the AOV kernel variants.
    pub kind_tests: [u32; super::OBJECT_KIND_COUNT as usize],
}

impl BounceStats {
    /// Adds another wave's counts to these.
    pub fn accumulate(&mut self, other: &BounceStats) {
        self.rays += other.rays;
        self.hits += other.hits;
        self.misses += other.misses;
        self.spawned += other.spawned;
        self.cut_depth += other.cut_depth;
        self.cut_contribution += other.cut_contribution;
        self.dropped += other.dropped;
        self.shadow_rays += other.shadow_rays;
        self.shadow_unoccluded += other.shadow_unoccluded;
        self.shadow_dropped += other.shadow_dropped;
        for (total, n) in self.kind_tests.iter_mut().zip(other.kind_tests) {
            *total += n;
        }
    }
}

/// What the AOV kernel variants record for one pixel.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct AovPixel {
    /// Grid cells visited by the walks of the pixel's rays and shadow rays.
    pub cells: u32,
    /// Primitive intersection tests of those walks.
    pub tests: u32,
    /// Rays in the pixel's ray tree (camera and secondary rays).
    pub rays: u32,
    /// Shadow rays tested for the pixel.
    pub shadow_rays: u32,
    /// Leaf crossings taken by the CSG sweeps of those walks.
    pub intervals: u32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
    /// First hit: shading normal facing the camera ray (xyz) and the hit's distance (w).
    pub normal_depth: [f32; 4],
    /// First hit: diffuse colour Od (rgb); w is 1 on a hit, 0 where the camera ray missed.
    pub albedo: [f32; 4],
}

/// Push constants of every kernel.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct PushConstants {
    pub bounce: u32,
    pub wave_slot: u32,
    /// First sample slot of the wave, and how many it holds.
    pub first_pixel: u32,
    pub pixel_count: u32,
    /// The pass: which of the pixel's samples the wave traces.
    pub sample_index: u32,
    /// Image pixel of the tile's slot 0 (the tile's corner less its filter margin; may be
    /// negative).
    pub tile_x0: i32,
    pub tile_y0: i32,
    /// Slots per row of the tile's sample film.
    pub tile_stride: u32,
    /// Pixels per row of the tile (without its margin).
    pub tile_width: u32,
    /// The tile's filter margin, in pixels on each side.
    pub apron: u32,
    /// Rows of the tile (without its margin).
    pub tile_height: u32,
    pub pad0: u32,
}

const _: () = {
    assert!(std::mem::size_of::<FrameParams>() == 432);
    assert!(std::mem::size_of::<GpuGrid>() == 80);
    assert!(std::mem::size_of::<GpuTree>() == 48);
    assert!(std::mem::size_of::<GpuMesh>() == super::GPU_MESH_BYTES as usize);
    assert!(std::mem::size_of::<GpuInstance>() == super::GPU_INSTANCE_BYTES as usize);
    assert!(std::mem::size_of::<GpuObject>() == super::GPU_OBJECT_BYTES as usize);
    assert!(std::mem::size_of::<GpuMaterial>() == super::GPU_MATERIAL_BYTES as usize);
    assert!(std::mem::size_of::<GpuLight>() == super::GPU_LIGHT_BYTES as usize);
    assert!(std::mem::size_of::<RayItem>() == 48);
    assert!(std::mem::size_of::<HitItem>() == 24);
    assert!(std::mem::size_of::<ShadowRay>() == 48);
    assert!(std::mem::size_of::<QueueCounters>() == 48);
    assert!(std::mem::size_of::<BounceStats>() == 88);
    assert!(std::mem::size_of::<PushConstants>() == 48);
    assert!(std::mem::size_of::<AovPixel>() == 64);
};
