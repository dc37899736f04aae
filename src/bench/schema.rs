//! The JSON of `luch bench --json` as types, one per suite, in the order they are written
//! (docs/profile-format.md, "Benchmark results"). Each suite's report builds its type and
//! serialises it; a reader deserialises [`BenchJson`], which tells the suites apart by the
//! leading `suite` field.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::Summary;
use crate::profile::names;
use crate::render::{Atomics, GeometryAccess};

/// Identifies the format of every suite's JSON; bumped when a field changes meaning or goes
/// away.
pub const BENCH_VERSION: u32 = 2;

/// A suite's results, tagged by `suite` ([`super::SUITES`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "suite")]
pub enum BenchJson {
    #[serde(rename = "render")]
    Render(RenderSuite),
    #[serde(rename = "grid")]
    Grid(GridSuite),
    #[serde(rename = "kernels")]
    Kernels(KernelSuite),
}

/// Suite `render`: whole frames per scene and setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSuite {
    /// [`BENCH_VERSION`].
    pub version: u32,
    pub device: String,
    pub driver: String,
    /// Timed frames per setting.
    pub repeat: usize,
    /// What the times are.
    pub timing: String,
    /// One per scene and setting, in the order measured.
    pub runs: Vec<RenderRun>,
    pub validation_messages: Vec<String>,
}

/// One scene at one setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderRun {
    /// The scene file's stem.
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub setting: RunSetting,
    /// Of one frame.
    pub rays: u64,
    pub shadow_rays: u64,
    /// GPU time of all dispatches per frame; `None` without timestamps.
    pub gpu_seconds: Option<Summary>,
    /// Host time of the render call per frame.
    pub wall_seconds: Summary,
    /// Per kernel name, its GPU time per frame.
    pub stage_seconds: BTreeMap<String, Summary>,
    /// (rays + shadow rays) per GPU second, in millions.
    pub mrays_per_second: Summary,
}

/// The swept values of a run; `None` where the renderer's default was used.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSetting {
    pub grid_density: Option<f64>,
    pub workgroup_size: Option<u32>,
    pub wave_size: Option<u32>,
    #[serde(with = "names::geometry_access_opt")]
    pub geometry_access: Option<GeometryAccess>,
    #[serde(with = "names::atomics_opt")]
    pub atomics: Option<Atomics>,
    /// N of N×N samples per pixel; absent unless swept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u32>,
    /// The sampler's name (grid, jittered, adaptive, random); absent unless swept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampler: Option<String>,
    /// The acceleration structures as `--accel` names them (`bvh`, `top:bvh,mesh:grid`);
    /// absent unless swept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel: Option<String>,
}

/// Suite `grid`: the acceleration structure per mesh, structure and grid density.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSuite {
    /// [`BENCH_VERSION`].
    pub version: u32,
    pub device: String,
    pub driver: String,
    /// Timed runs per measurement.
    pub repeat: usize,
    /// Primary rays are a `primary_size × primary_size` image.
    pub primary_size: u32,
    pub random_rays: usize,
    /// What the times are.
    pub timing: String,
    /// One per setting: each structure in the order given, the grid at each density.
    pub runs: Vec<GridRun>,
    pub validation_messages: Vec<String>,
}

/// Every mesh in one setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridRun {
    /// The structure of both levels, as `--accel` names it.
    pub accel: String,
    /// The grid density λ; `None` for a tree.
    pub grid_density: Option<f64>,
    pub meshes: Vec<GridMesh>,
}

/// One mesh: its structure, and four ray timings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridMesh {
    pub name: String,
    pub triangles: usize,
    /// The grid's cells per axis; `None` for a tree.
    pub resolution: Option<[u32; 3]>,
    /// Grid cells or tree nodes.
    pub nodes: usize,
    /// Cells or leaves without references.
    pub empty: usize,
    pub references: usize,
    pub references_per_triangle: f64,
    /// The deepest leaf's level (0 for a grid).
    pub depth: usize,
    /// Bytes of the mesh's structure (cells or nodes, and references).
    pub accel_bytes: usize,
    pub accel_bytes_per_triangle: f64,
    /// Bytes of all scene geometry uploaded.
    pub geometry_bytes: usize,
    pub geometry_bytes_per_triangle: f64,
    pub build_seconds: Summary,
    pub primary_closest: RayRate,
    pub primary_any: RayRate,
    pub random_closest: RayRate,
    pub random_any: RayRate,
    /// Rays of the batch that misses everything.
    pub overhead_rays: usize,
    /// Wall-clock seconds of that batch: the transfers' cost.
    pub overhead_seconds: Summary,
    /// Rays where closest and any hit disagree (0).
    pub hit_disagreements: usize,
    /// The geometry arrays reached by device address.
    pub addressed_arrays: Vec<String>,
    /// The geometry and scene arrays read through texel buffers.
    #[serde(default)]
    pub texel_arrays: Vec<String>,
}

/// One kernel over one batch of rays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RayRate {
    pub rays: usize,
    pub hits: usize,
    /// Wall-clock, transfers included.
    pub seconds: Summary,
    pub mrays_per_second: f64,
    /// Median seconds less the transfer overhead; `None` when not positive.
    pub net_seconds: Option<f64>,
    pub net_mrays_per_second: Option<f64>,
    /// The kernel's timestamp span; `None` without timestamps.
    pub gpu_seconds: Option<Summary>,
    pub gpu_mrays_per_second: Option<f64>,
}

/// Suite `kernels`: single kernels over the same rays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KernelSuite {
    /// [`BENCH_VERSION`].
    pub version: u32,
    pub device: String,
    pub driver: String,
    pub repeat: usize,
    /// What the times are.
    pub timing: String,
    pub rungs: Vec<KernelRung>,
    pub validation_messages: Vec<String>,
}

/// One rung on one set of rays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KernelRung {
    /// What the rung runs.
    pub name: String,
    /// The SPIR-V kernel timed.
    pub kernel: String,
    /// The rays it ran on.
    pub rays_name: String,
    pub rays: usize,
    /// GPU seconds of one dispatch.
    pub gpu_seconds: Summary,
    /// The GPU seconds of each timed run, round by round (round k ran every rung once).
    pub samples: Vec<f64>,
    pub mrays_per_second: f64,
    /// What its hit records were compared with (`CPU`, or another rung of the same rays);
    /// `None` for a rung whose records are not checked.
    pub checked_against: Option<String>,
    /// Rays whose records differ from that reference; `None` when not checked.
    pub mismatches: Option<usize>,
}
