//! The profile's JSON as types: what `luch render --profile` writes, field by field, in the order
//! it writes them. The writer ([`super::Profile`]) fills these structs and serialises them; a
//! reader deserialises them. docs/profile-format.md describes every field, and a test checks the
//! two against each other.
//!
//! The structs refuse fields they do not name (`deny_unknown_fields`), so a profile that holds
//! more than its schema says fails to read rather than losing data silently.

use std::collections::BTreeMap;

use ash::vk;
use serde::{Deserialize, Serialize};

use super::names;
use crate::render::{Atomics, FilmAtomics, GeometryAccess, Stage};

/// Identifies the format; bumped when a field is added, changes meaning or goes away (the types
/// refuse fields they do not name). 2: object counts of every kind. 3: CSG intervals under
/// `costs`.
pub const PROFILE_VERSION: u32 = 5;

/// The value of [`Profile::format`].
pub const PROFILE_FORMAT: &str = "luch-profile";

/// A whole profile: one render, one or more frames.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Always [`PROFILE_FORMAT`].
    pub format: String,
    /// [`PROFILE_VERSION`] of the writer.
    pub version: u32,
    /// The luch release that wrote it.
    pub luch_version: String,
    /// The device of the first renderer (the only one unless several shared the frames).
    pub device: Device,
    /// Every device that rendered, in order: a record's `device` is an index into it.
    pub devices: Vec<Device>,
    pub scene: Scene,
    pub settings: Settings,
    /// Host work outside the frames, in start order.
    pub host: Vec<Span>,
    pub frames: Vec<Frame>,
}

/// Host work on the host clock: milliseconds since the process's first timed step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Span {
    pub name: String,
    /// Index into `devices` of the device whose work it was (0 for the process's own).
    pub device: u32,
    pub start_ms: f64,
    pub duration_ms: f64,
}

/// The Vulkan device, as `luch devices` prints it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Device {
    pub name: String,
    #[serde(rename = "type")]
    pub device_type: DeviceType,
    pub driver: String,
    /// `major.minor.patch`.
    pub api_version: String,
    pub subgroup_size: u32,
    /// Nanoseconds per timestamp tick; `None` when the queue has no timestamps.
    pub timestamp_period_ns: Option<f64>,
    pub timestamp_valid_bits: u32,
    /// Whether `--film float` is available.
    pub float_atomics: bool,
    pub limits: Limits,
}

/// The kind of a device, spelt as `luch devices` spells it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DeviceType {
    #[serde(rename = "discrete GPU")]
    DiscreteGpu,
    #[serde(rename = "integrated GPU")]
    IntegratedGpu,
    #[serde(rename = "virtual GPU")]
    VirtualGpu,
    #[serde(rename = "CPU")]
    Cpu,
    #[default]
    #[serde(rename = "other")]
    Other,
}

impl From<vk::PhysicalDeviceType> for DeviceType {
    fn from(t: vk::PhysicalDeviceType) -> DeviceType {
        match t {
            vk::PhysicalDeviceType::DISCRETE_GPU => DeviceType::DiscreteGpu,
            vk::PhysicalDeviceType::INTEGRATED_GPU => DeviceType::IntegratedGpu,
            vk::PhysicalDeviceType::VIRTUAL_GPU => DeviceType::VirtualGpu,
            vk::PhysicalDeviceType::CPU => DeviceType::Cpu,
            _ => DeviceType::Other,
        }
    }
}

/// The device limits that bound the renderer's choices.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    pub max_storage_buffer_range: u32,
    pub max_uniform_buffer_range: u32,
    #[serde(default)]
    pub max_texel_buffer_elements: u32,
    pub max_push_constants_size: u32,
    pub max_compute_workgroup_count: [u32; 3],
    pub max_compute_workgroup_size: [u32; 3],
    pub max_compute_workgroup_invocations: u32,
}

/// What the scene holds and what it put on the GPU.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The scene file as given.
    pub path: String,
    pub width: u32,
    pub height: u32,
    pub max_depth: u32,
    pub min_contribution: f64,
    pub objects: Objects,
    /// Point lights.
    pub lights: usize,
    /// Triangles of all meshes, each mesh counted once.
    pub mesh_triangles: usize,
    /// The acceleration structures, as `--accel` names them (`grid`, `top:bvh,mesh:grid`).
    pub accel: String,
    /// The top level's structure and each mesh's (in the order the scene first uses it),
    /// whatever their kinds.
    pub top_accel: Accel,
    pub mesh_accels: Vec<Accel>,
    /// The grids' own figures; all zero where that level is not a grid.
    pub top_grid: Grid,
    /// One per mesh, in the order the scene first uses it.
    pub mesh_grids: Vec<Grid>,
    /// Bytes of all scene geometry uploaded.
    pub geometry_bytes: usize,
    /// Every GPU buffer the renderer keeps.
    pub buffers: Vec<Buffer>,
}

/// Scene objects by kind.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Objects {
    pub spheres: usize,
    pub planes: usize,
    /// Lone triangles.
    pub triangles: usize,
    pub mesh_instances: usize,
    pub boxes: usize,
    pub disks: usize,
    pub cylinders: usize,
    pub cones: usize,
    pub tori: usize,
    pub quadrics: usize,
    pub csgs: usize,
    pub blobs: usize,
}

impl Objects {
    /// The objects of a scene, counted by kind.
    pub fn of(scene: &crate::scene::Scene) -> Objects {
        use crate::shape::Kind;
        let mut o = Objects::default();
        for object in &scene.objects {
            let count = match object.shape.kind() {
                Kind::Sphere => &mut o.spheres,
                Kind::Plane => &mut o.planes,
                Kind::Triangle => &mut o.triangles,
                Kind::Mesh => &mut o.mesh_instances,
                Kind::Box => &mut o.boxes,
                Kind::Disk => &mut o.disks,
                Kind::Cylinder => &mut o.cylinders,
                Kind::Cone => &mut o.cones,
                Kind::Torus => &mut o.tori,
                Kind::Quadric => &mut o.quadrics,
                Kind::Csg => &mut o.csgs,
                Kind::Blob => &mut o.blobs,
            };
            *count += 1;
        }
        o
    }
}

/// A uniform grid: the top-level one or a mesh's.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// Cells per axis.
    pub resolution: [u32; 3],
    /// The product of `resolution`.
    pub cells: u64,
    pub empty_cells: usize,
    /// Primitives offered to the build.
    pub primitives: usize,
    /// Cell → primitive entries.
    pub references: usize,
    /// Bytes of cell ranges and references.
    pub bytes: usize,
    /// Host time of the build.
    pub build_ms: f64,
}

/// One acceleration structure, whatever its kind.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Accel {
    /// `grid`, `bvh`, `kdtree` or `octree`.
    pub kind: String,
    /// Primitives offered to the build.
    pub primitives: usize,
    /// Grid cells, or tree nodes.
    pub nodes: usize,
    /// Entries of the reference array.
    pub references: usize,
    /// The deepest leaf's level (0 for a grid).
    pub depth: usize,
    /// Bytes the kernels read for it (cells or nodes, and references).
    pub bytes: usize,
    /// `bytes` per primitive offered.
    pub bytes_per_primitive: f64,
    /// Host time of the build.
    pub build_ms: f64,
}

/// A GPU buffer, by its debug name.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Buffer {
    pub name: String,
    pub bytes: u64,
}

/// The renderer settings in effect.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// `FixedPoint` or `Float`.
    #[serde(with = "names::film")]
    pub film: FilmAtomics,
    /// λ, cells per primitive.
    pub grid_density: f64,
    /// The acceleration structures in effect, as `--accel` names them.
    pub accel: String,
    pub workgroup_size: u32,
    pub wave_size: u32,
    pub ray_capacity: u32,
    pub shadow_capacity: u32,
    /// Whether the AOV kernel variants ran.
    pub aov: bool,
    /// As `--geometry-access` asked.
    #[serde(with = "names::geometry_access")]
    pub geometry_access: GeometryAccess,
    /// As `--atomics` asked.
    #[serde(with = "names::atomics")]
    pub atomics: Atomics,
    /// The geometry arrays the kernels reached by device address, by buffer name.
    pub addressed_arrays: Vec<String>,
    /// The geometry and scene arrays the kernels read through texel buffers, by buffer name.
    #[serde(default)]
    pub texel_arrays: Vec<String>,
}

/// One rendered frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Frame {
    pub index: usize,
    /// Host time of the whole render call.
    pub wall_ms: f64,
    /// Sum of the dispatches' `gpu_ms`; `None` without timestamps.
    pub gpu_ms: Option<f64>,
    /// Host time of the frame's first timestamp (GPU time 0).
    pub gpu_anchor_ms: Option<f64>,
    pub gpu_clock: GpuClock,
    /// Rays traced over the waves kept.
    pub rays: u64,
    /// Shadow rays tested over the waves kept.
    pub shadow_rays: u64,
    /// Rays lost to full queues.
    pub dropped: u64,
    /// (`rays` + `shadow_rays`) per second of GPU time (of wall time without timestamps), in
    /// millions.
    pub mrays_per_s: f64,
    /// Waves kept.
    pub waves: u32,
    /// Waves traced again in two halves.
    pub retraced_waves: u32,
    /// Length of `dispatches`.
    pub dispatch_count: usize,
    /// Per kernel dispatched, in pipeline order.
    #[serde(with = "names::stage_map")]
    pub stages: BTreeMap<Stage, StageTotal>,
    /// The traversal work of the frame, with `--aov`.
    pub costs: Option<Costs>,
    /// Per bounce 0…max_depth, over the waves kept.
    pub bounces: Vec<FrameBounce>,
    /// Every wave traced, retraced ones included, in order.
    pub wave_log: Vec<Wave>,
    /// Every kernel dispatched, in recording order.
    pub dispatches: Vec<Dispatch>,
    /// This frame's host work.
    pub host: Vec<Span>,
}

/// How a frame's `gpu_anchor_ms` was found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum GpuClock {
    /// The device's timestamp counter read against the host clock.
    #[default]
    #[serde(rename = "calibrated")]
    Calibrated,
    /// GPU time 0 put at the host time of the first submission.
    #[serde(rename = "first submission")]
    FirstSubmission,
}

/// One stage's dispatches over a frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageTotal {
    pub dispatches: usize,
    /// `None` without timestamps.
    pub gpu_ms: Option<f64>,
}

/// A frame's traversal work, from the `cells`, `tests` and `intervals` AOVs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Costs {
    pub cells: u64,
    pub tests: u64,
    /// Leaf crossings taken by CSG sweeps.
    pub intervals: u64,
    /// Over rays and shadow rays.
    pub cells_per_ray: f64,
    pub tests_per_ray: f64,
    pub intervals_per_ray: f64,
    /// `tests` by kind (`sphere`, `box`, …; `mesh` counts mesh triangles), kinds tested only.
    pub tests_by_kind: BTreeMap<String, u64>,
    /// `tests_by_kind` over rays and shadow rays.
    pub tests_per_ray_by_kind: BTreeMap<String, f64>,
}

/// The counters of one bounce, counted by the kernels with atomics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Counters {
    /// Taken from the queue at this bounce.
    pub rays: u64,
    pub hits: u64,
    pub misses: u64,
    /// Secondary rays the shading asked for.
    pub spawned: u64,
    /// Of `spawned`, not traced: past `max_depth`.
    pub cut_depth: u64,
    /// Of `spawned`, not traced: weight below `min_contribution`.
    pub cut_contribution: u64,
    /// Lost: the next queue was full.
    pub dropped: u64,
    /// Queued.
    pub shadow_rays: u64,
    /// Reached their light.
    pub shadow_unoccluded: u64,
    pub shadow_dropped: u64,
}

impl Counters {
    /// Adds another wave's counters to these.
    pub fn add(&mut self, o: &Counters) {
        self.rays += o.rays;
        self.hits += o.hits;
        self.misses += o.misses;
        self.spawned += o.spawned;
        self.cut_depth += o.cut_depth;
        self.cut_contribution += o.cut_contribution;
        self.dropped += o.dropped;
        self.shadow_rays += o.shadow_rays;
        self.shadow_unoccluded += o.shadow_unoccluded;
        self.shadow_dropped += o.shadow_dropped;
    }
}

/// A frame's counters of one bounce, with its number and GPU time.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameBounce {
    #[serde(flatten)]
    pub counters: Counters,
    pub bounce: usize,
    /// All stages of the bounce except `camera_rays` and `resolve_film`, retraced waves
    /// included; `None` without timestamps.
    pub gpu_ms: Option<f64>,
}

/// One wave traced.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wave {
    /// Index into `devices` of the device that traced it.
    pub device: u32,
    /// Order in which its device traced it.
    pub index: u32,
    /// Submission it ran in.
    pub batch: u32,
    pub first_pixel: u32,
    pub pixels: u32,
    /// Whether a queue overflowed, so its pixels were traced again as two new waves.
    pub retraced: bool,
    /// Sum of its dispatches' GPU times; `None` without timestamps.
    pub gpu_ms: Option<f64>,
    /// Its own counters per bounce.
    pub bounces: Vec<Counters>,
}

/// One kernel dispatched.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dispatch {
    /// Index into `devices` of the device that ran it.
    pub device: u32,
    #[serde(with = "names::stage")]
    pub stage: Stage,
    /// The `index` of its wave in `wave_log`, among the waves of the same `device`.
    pub wave: u32,
    pub bounce: u32,
    /// Submission it ran in.
    pub batch: u32,
    /// Its GPU begin since the frame's first timestamp.
    pub gpu_start_ms: Option<f64>,
    pub gpu_ms: Option<f64>,
    /// Queue traffic, from its wave's counters.
    pub items_in: u64,
    pub items_out: u64,
    /// `items_in` per second of `gpu_ms`, in millions.
    pub mitems_per_s: Option<f64>,
}
