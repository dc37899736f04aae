//! `luch bench`: measurements of whole renders and of the acceleration structure.
//!
//! Suite `render` (the default, [`scenes`]) renders the scenes under `scenes/bench/`, per
//! setting of a sweep over grid density, workgroup size and wave size.
//!
//! Suite `grid` measures, for the Stanford bunny and dragon and for bumpy tori of 50 k, 200 k,
//! 800 k and 3.2 M triangles (up to [`BenchOptions::max_triangles`]): the grid's resolution,
//! references and bytes per triangle, its CPU build time, and closest-hit and any-hit rays per
//! second for primary rays (a pinhole camera framing the mesh) and random rays (origins uniform
//! in the mesh's bounds enlarged 1.5×, directions uniform on the sphere). Every timing is a
//! median over [`BenchOptions::repeat`] runs, taken round-robin over densities and batches after
//! one warm-up run per kernel (Mesa compiles a kernel on its first dispatch).
//!
//! Suite `kernels` ([`kernels`]) is a ladder of single kernels over the same rays — an empty
//! dispatch, ray load/store, slab tests, geometry loads through bindings and by device address,
//! triangle tests in three layouts, queue pushes and film adds with and without atomics, the
//! grid walk without primitive tests, closest_hit, and shade with and without its atomics.
//!
//! Results and their analysis: docs/BENCHMARKS.md.
//!
//! Ray timings are host wall-clock times of [`Renderer::intersect_timed`], which include the
//! upload of the rays and the readback of the hits, and GPU times of its intersection kernel
//! from timestamp queries. Each renderer also times a batch of rays that miss the top-level
//! grid at once, which costs the same transfers and almost no traversal; the report keeps that
//! overhead and a "net" rate with it subtracted.
//!
//! A sweep (`grid-density=1,2,4`, `accel=grid,bvh,bvh4,bvh8,kdtree,octree`) reruns everything per grid
//! density λ and per acceleration structure (a tree once, whatever λ) and adds summary tables,
//! each setting against each rate, from which the best can be read. Every mesh's batches are
//! timed round-robin over the settings.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use glam::Vec3;

use crate::accel::kdtree::KdTree;
use crate::accel::octree::Octree;
use crate::accel::wide::{Bvh4, Bvh8};
use crate::accel::{AccelChoice, AccelKind, Bvh, Grid, Triangles, DEFAULT_DENSITY};
use crate::gpu::{HitItem, RayItem};
use crate::render::{CameraBasis, RenderOptions, Renderer};
use crate::rng::Rng;
use crate::scene::{Camera, FovAxis, Mesh, Scene};
use crate::vk::{Context, ContextDesc, DeviceSelector, Validation};
use crate::{Error, Result};

mod kernel_data;
mod kernel_report;
pub mod kernels;
mod meshes;
mod report;
pub mod scenes;
pub mod schema;
#[cfg(test)]
mod tests;

pub use kernel_report::{Check, KernelReport, Rung};
pub use meshes::torus;
pub use report::{BenchReport, MeshResult, RayTiming, StructureRun, Summary};
pub use scenes::{SceneReport, SceneRun, Setting};
pub use schema::{BenchJson, BENCH_VERSION};

use meshes::mesh_list;

/// The suites [`run`] knows; the first is the default.
pub const SUITES: [&str; 3] = [SUITE_RENDER, SUITE_GRID, SUITE_KERNELS];
pub const SUITE_RENDER: &str = "render";
pub const SUITE_GRID: &str = "grid";
pub const SUITE_KERNELS: &str = "kernels";

/// Where the render suite's scenes are, relative to the repository root.
pub const DEFAULT_SCENES_DIR: &str = "scenes/bench";

/// The sweep key for the grid density λ.
pub const SWEEP_GRID_DENSITY: &str = "grid-density";

/// The sweep key for the acceleration structure.
pub const SWEEP_ACCEL: &str = "accel";

/// Triangles of the smallest generated mesh; each next one has four times as many.
pub const PROCEDURAL_BASE_TRIANGLES: usize = 50_000;

/// Default bound on the generated meshes' triangle count: 50 k, 200 k, 800 k and 3.2 M.
pub const DEFAULT_MAX_TRIANGLES: usize = 3_200_000;

/// Field of view of the primary rays' camera.
const CAMERA_FOV_DEGREES: f32 = 45.0;

/// What to measure and how often.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// The suite: `grid`.
    pub suite: String,
    /// Timed runs per measurement (after the warm-up); medians are over these.
    pub repeat: usize,
    /// Parameters to sweep, as `(key, values)`. Suite `grid` knows `grid-density` (λ values)
    /// and `accel` (one kind each, for both levels); without them it runs once, on the grid at
    /// [`DEFAULT_DENSITY`].
    pub sweep: Vec<(String, Vec<String>)>,
    /// Largest generated mesh, in triangles (the bunny and the dragon are always measured).
    pub max_triangles: usize,
    /// Primary rays are a `primary_size × primary_size` camera image.
    pub primary_size: u32,
    /// Random rays per measurement.
    pub random_rays: usize,
    /// Where `bunny.obj` and `dragon.obj.gz` are (suite `grid`).
    pub mesh_dir: PathBuf,
    /// The scene files of suite `render`: every `.toml` in this directory.
    pub scenes_dir: PathBuf,
    /// Suite `kernels` runs only the rungs named here (a rung's name, `shade`, or its rays and
    /// name, `bunny random: closest_hit (address)`); all of them when empty. Other suites take
    /// none.
    pub rungs: Vec<String>,
    pub device: DeviceSelector,
    pub validation: Validation,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            suite: SUITE_RENDER.into(),
            repeat: 5,
            sweep: Vec::new(),
            max_triangles: DEFAULT_MAX_TRIANGLES,
            primary_size: 512,
            random_rays: 1 << 18,
            mesh_dir: PathBuf::from("scenes/meshes"),
            scenes_dir: PathBuf::from(DEFAULT_SCENES_DIR),
            rungs: Vec::new(),
            device: DeviceSelector::Auto,
            validation: Validation::Off,
        }
    }
}

/// Parses a command-line sweep, `key=v1,v2,...`, into a [`BenchOptions::sweep`] entry.
pub fn parse_sweep(text: &str) -> Result<(String, Vec<String>)> {
    let invalid = |msg: String| Error::InvalidArgument {
        what: "bench sweep",
        msg,
    };
    let (key, values) = text
        .split_once('=')
        .ok_or_else(|| invalid(format!("{text:?}: expected KEY=V1,V2,...")))?;
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    Ok((key.trim().to_string(), values))
}

/// What a suite measured.
#[derive(Clone, Debug, PartialEq)]
pub enum SuiteReport {
    Render(SceneReport),
    Grid(BenchReport),
    Kernels(KernelReport),
}

impl SuiteReport {
    /// Human-readable Markdown tables.
    pub fn table(&self) -> String {
        match self {
            SuiteReport::Render(r) => r.table(),
            SuiteReport::Grid(r) => r.table(),
            SuiteReport::Kernels(r) => r.table(),
        }
    }

    /// What [`SuiteReport::json`] writes.
    pub fn schema(&self) -> BenchJson {
        match self {
            SuiteReport::Render(r) => BenchJson::Render(r.schema()),
            SuiteReport::Grid(r) => BenchJson::Grid(r.schema()),
            SuiteReport::Kernels(r) => BenchJson::Kernels(r.schema()),
        }
    }

    /// Machine-readable JSON, pretty-printed: [`SuiteReport::schema`].
    pub fn json(&self) -> Result<String> {
        serde_json::to_string_pretty(&self.schema()).map_err(|e| Error::InvalidArgument {
            what: "bench report",
            msg: e.to_string(),
        })
    }

    /// Validation-layer messages seen (only with validation on).
    pub fn validation_messages(&self) -> &[String] {
        match self {
            SuiteReport::Render(r) => &r.validation_messages,
            SuiteReport::Grid(r) => &r.validation_messages,
            SuiteReport::Kernels(r) => &r.validation_messages,
        }
    }
}

/// Runs the suite `options.suite`.
pub fn run(options: &BenchOptions) -> Result<SuiteReport> {
    if options.suite != SUITE_KERNELS && !options.rungs.is_empty() {
        return Err(Error::InvalidArgument {
            what: "bench rung",
            msg: format!("only suite {SUITE_KERNELS} has rungs to choose"),
        });
    }
    if options.suite == SUITE_RENDER {
        scenes::run(options).map(SuiteReport::Render)
    } else if options.suite == SUITE_KERNELS {
        kernels::run(options).map(SuiteReport::Kernels)
    } else {
        run_grid(options).map(SuiteReport::Grid)
    }
}

/// Runs suite `grid`.
///
/// Options are checked before any device work: a repeat of 0, an unknown suite or sweep key, a
/// repeated key, or a λ that is not a positive number is [`Error::InvalidArgument`].
pub fn run_grid(options: &BenchOptions) -> Result<BenchReport> {
    let settings = check(options)?;
    let context = Arc::new(Context::new(&ContextDesc {
        device: options.device.clone(),
        validation: options.validation,
    })?);
    let mut report = BenchReport {
        suite: options.suite.clone(),
        device: context.info.name.clone(),
        driver: context.info.driver.clone(),
        repeat: options.repeat,
        primary_size: options.primary_size,
        random_rays: options.random_rays,
        runs: settings
            .iter()
            .map(|&(accel, density)| StructureRun {
                accel,
                density,
                meshes: Vec::new(),
            })
            .collect(),
        validation_messages: Vec::new(),
    };
    for (name, source) in mesh_list(options) {
        let mesh = source.load()?;
        let seed = 0x9e37_79b9_7f4a_7c15u64 ^ mesh.triangles.len() as u64;
        let bench = MeshBench::new(&name, mesh, options, seed);
        let started = Instant::now();
        let results = bench.measure(&context, &settings, options.repeat)?;
        log::info!(
            "bench: {name} ({} triangles) measured in {:.1} s",
            bench.mesh().triangles.len(),
            started.elapsed().as_secs_f64()
        );
        for (run, result) in report.runs.iter_mut().zip(results) {
            run.meshes.push(result);
        }
    }
    report.validation_messages = context.validation_messages();
    Ok(report)
}

/// Checks the options; returns the settings to run: each structure swept, the grid at each
/// density swept (a tree ignores λ and runs once).
fn check(options: &BenchOptions) -> Result<Vec<(AccelKind, Option<f32>)>> {
    let invalid = |what, msg: String| Error::InvalidArgument { what, msg };
    if options.suite != SUITE_GRID {
        return Err(invalid(
            "bench suite",
            format!(
                "{:?}: known suites are {}",
                options.suite,
                SUITES.join(", ")
            ),
        ));
    }
    if options.repeat == 0 {
        return Err(invalid("bench repeat", "must be at least 1".into()));
    }
    if options.max_triangles < 8 {
        return Err(invalid(
            "bench max triangles",
            format!("{}: must be at least 8", options.max_triangles),
        ));
    }
    if options.primary_size == 0 || options.random_rays == 0 {
        return Err(invalid(
            "bench ray count",
            "primary size and random rays must be at least 1".into(),
        ));
    }
    let (mut densities, mut accels) = (None, None);
    for (key, values) in &options.sweep {
        if key != SWEEP_GRID_DENSITY && key != SWEEP_ACCEL {
            return Err(invalid(
                "bench sweep",
                format!(
                    "unknown key {key:?}; known keys (suite grid): {SWEEP_GRID_DENSITY}, {SWEEP_ACCEL}"
                ),
            ));
        }
        let seen = if key == SWEEP_ACCEL {
            accels.is_some()
        } else {
            densities.is_some()
        };
        if seen {
            return Err(invalid("bench sweep", format!("{key} given twice")));
        }
        if values.is_empty() {
            return Err(invalid("bench sweep", format!("{key} has no values")));
        }
        if key == SWEEP_ACCEL {
            let kinds = values
                .iter()
                .map(|v| {
                    AccelKind::parse(v.trim()).ok_or_else(|| {
                        invalid(
                            "bench accel",
                            format!(
                                "{v:?}: suite grid measures one mesh, so one kind for both \
                                 levels: {}",
                                AccelKind::names()
                            ),
                        )
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            accels = Some(kinds);
            continue;
        }
        let parsed = values
            .iter()
            .map(|v| match v.trim().parse::<f32>() {
                Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
                _ => Err(invalid(
                    "grid density",
                    format!("{v:?}: must be a positive number"),
                )),
            })
            .collect::<Result<Vec<f32>>>()?;
        densities = Some(parsed);
    }
    let densities = densities.unwrap_or_else(|| vec![DEFAULT_DENSITY]);
    let mut settings = Vec::new();
    for kind in accels.unwrap_or_else(|| vec![AccelKind::Grid]) {
        if kind == AccelKind::Grid {
            settings.extend(densities.iter().map(|&d| (kind, Some(d))));
        } else {
            settings.push((kind, None));
        }
    }
    Ok(settings)
}

/// What one build of a mesh's structure made.
struct Built {
    seconds: f64,
    /// The grid's cells per axis; `None` for a tree.
    resolution: Option<[u32; 3]>,
    /// Grid cells or tree nodes.
    nodes: usize,
    /// Cells or leaves without references.
    empty: usize,
    references: usize,
    bytes: usize,
    /// The deepest leaf's level (0 for a grid).
    depth: usize,
}

/// The [`Built`] of a tree from its build statistics `$stats` (whose types share these fields),
/// its empty leaves given by `$empty` over them, named `$s`.
macro_rules! tree_built {
    ($stats:expr, |$s:ident| $empty:expr) => {{
        let $s = $stats;
        Built {
            seconds: $s.build_seconds,
            resolution: None,
            nodes: $s.nodes,
            empty: $empty,
            references: $s.references,
            bytes: $s.bytes,
            depth: $s.max_depth,
        }
    }};
}

/// Builds the structure of kind `kind` over `triangles` (a grid at `density`) on the CPU.
fn build_structure(kind: AccelKind, triangles: &Triangles<'_>, density: f32) -> Built {
    match kind {
        AccelKind::Grid => {
            let (grid, s) = Grid::build(triangles, density);
            Built {
                seconds: s.build_seconds,
                resolution: Some(grid.resolution),
                nodes: grid.resolution.iter().map(|&n| n as usize).product(),
                empty: s.empty_cells,
                references: s.references,
                bytes: s.bytes,
                depth: 0,
            }
        }
        AccelKind::Bvh => tree_built!(Bvh::build(triangles).1, |s| 0),
        AccelKind::Bvh4 => tree_built!(Bvh4::build(triangles).1, |s| 0),
        AccelKind::Bvh8 => tree_built!(Bvh8::build(triangles).1, |s| 0),
        AccelKind::KdTree => tree_built!(KdTree::build(triangles).1, |s| s.empty_leaves),
        AccelKind::Octree => tree_built!(Octree::build(triangles).1, |s| s.empty_leaves),
    }
}

/// One mesh, its scene and its ray batches, measured at any density.
struct MeshBench {
    name: String,
    scene: Scene,
    primary: Vec<RayItem>,
    random: Vec<RayItem>,
    /// Rays that miss the scene's top-level grid: what a batch costs without traversal.
    misses: Vec<RayItem>,
}

impl MeshBench {
    fn new(name: &str, mesh: Mesh, options: &BenchOptions, seed: u64) -> MeshBench {
        let (lo, hi) = mesh.bounds();
        let center = (lo + hi) * 0.5;
        let extent = (hi - lo).max_element().max(1e-6);
        let size = options.primary_size;
        // From +z, close enough that the front face of the bounds fills the square image.
        let half = ((hi - lo) * 0.5).max(Vec3::splat(1e-6));
        let distance = half.x.max(half.y) / (0.5 * CAMERA_FOV_DEGREES.to_radians()).tan() + half.z;
        let mut scene = Scene::of_mesh(mesh);
        scene.camera = Camera {
            position: center + Vec3::new(0.0, 0.0, distance),
            look_at: center,
            up: Vec3::Y,
            fov_degrees: CAMERA_FOV_DEGREES,
            fov_axis: FovAxis::Vertical,
            width: size,
            height: size,
            ..scene.camera
        };
        let basis = CameraBasis::new(&scene);
        let eye = scene.camera.position.to_array();
        let primary = (0..size * size)
            .map(|p| {
                let d = basis.ray_direction(p % size, p / size, size, size);
                RayItem::new(eye, d.to_array())
            })
            .collect();
        let mut rng = Rng(seed | 1);
        let spread = (hi - lo) * 0.75;
        let random = (0..options.random_rays)
            .map(|_| {
                let r = Vec3::new(rng.unit(), rng.unit(), rng.unit());
                let origin = center - spread + 2.0 * spread * r;
                RayItem::new(origin.to_array(), rng.direction().to_array())
            })
            .collect();
        let away = center + Vec3::new(0.0, 0.0, 4.0 * extent);
        let misses = (0..options.random_rays.max(primary_count(options)))
            .map(|_| RayItem::new(away.to_array(), [0.0, 0.0, 1.0]))
            .collect();
        MeshBench {
            name: name.to_string(),
            scene,
            primary,
            random,
            misses,
        }
    }

    fn mesh(&self) -> &Mesh {
        &self.scene.meshes[0]
    }

    /// Measures the mesh in every setting (structure and grid density). Repeats are taken
    /// round-robin over settings and batches, so that a slow spell of a shared machine falls on
    /// all of them alike.
    fn measure(
        &self,
        context: &Arc<Context>,
        settings: &[(AccelKind, Option<f32>)],
        repeat: usize,
    ) -> Result<Vec<MeshResult>> {
        let mesh = self.mesh();
        let triangles = Triangles {
            positions: &mesh.positions,
            triangles: &mesh.triangles,
        };
        let mut build = vec![Vec::with_capacity(repeat); settings.len()];
        let mut built = Vec::with_capacity(settings.len());
        for r in 0..repeat {
            for (d, &(kind, density)) in settings.iter().enumerate() {
                let b = build_structure(kind, &triangles, density.unwrap_or(DEFAULT_DENSITY));
                build[d].push(b.seconds);
                if r == 0 {
                    built.push(b);
                }
            }
        }
        let batch = self.primary.len().max(self.random.len()).max(1) as u32;
        let renderers = settings
            .iter()
            .map(|&(kind, density)| {
                Renderer::new(
                    context,
                    &self.scene,
                    RenderOptions {
                        grid_density: density,
                        accel: Some(AccelChoice::both(kind)),
                        ray_capacity: Some(batch),
                        ..Default::default()
                    },
                )
            })
            .collect::<Result<Vec<_>>>()?;
        let batches: [(&[RayItem], bool); 5] = [
            (&self.primary, false),
            (&self.primary, true),
            (&self.random, false),
            (&self.random, true),
            (&self.misses, false),
        ];
        // Warm-up: the first dispatch of each kernel compiles it.
        for renderer in &renderers {
            renderer.intersect(&self.primary, false)?;
            renderer.intersect(&self.primary, true)?;
        }
        let mut seconds = vec![vec![Vec::with_capacity(repeat); batches.len()]; settings.len()];
        let mut gpu_seconds: Vec<Vec<Vec<f64>>> =
            vec![vec![Vec::with_capacity(repeat); batches.len()]; settings.len()];
        let mut hits: Vec<Vec<Vec<HitItem>>> =
            vec![vec![Vec::new(); batches.len()]; settings.len()];
        for _ in 0..repeat {
            for (d, renderer) in renderers.iter().enumerate() {
                for (k, &(rays, any_hit)) in batches.iter().enumerate() {
                    let started = Instant::now();
                    let (h, gpu) = renderer.intersect_timed(rays, any_hit)?;
                    seconds[d][k].push(started.elapsed().as_secs_f64());
                    hits[d][k] = h;
                    if let Some(gpu) = gpu {
                        gpu_seconds[d][k].push(gpu);
                    }
                }
            }
        }
        let mut results = Vec::with_capacity(settings.len());
        for ((d, renderer), structure) in renderers.iter().enumerate().zip(built) {
            let overhead = Summary::of(&seconds[d][4]);
            let overhead_rays = self.misses.len();
            let timing = |k: usize| {
                let rays = batches[k].0.len();
                let summary = Summary::of(&seconds[d][k]);
                let net = summary.median - overhead.median * rays as f64 / overhead_rays as f64;
                RayTiming {
                    rays,
                    hits: count_hits(&hits[d][k], batches[k].1),
                    seconds: summary,
                    net_seconds: (net > 0.0).then_some(net),
                    gpu_seconds: (gpu_seconds[d][k].len() == repeat)
                        .then(|| Summary::of(&gpu_seconds[d][k])),
                }
            };
            let hit_disagreements =
                disagreements(&hits[d][0], &hits[d][1]) + disagreements(&hits[d][2], &hits[d][3]);
            results.push(MeshResult {
                name: self.name.clone(),
                triangles: mesh.triangles.len(),
                resolution: structure.resolution,
                nodes: structure.nodes,
                empty: structure.empty,
                references: structure.references,
                depth: structure.depth,
                accel_bytes: structure.bytes,
                geometry_bytes: renderer.geometry_bytes(),
                build_seconds: Summary::of(&build[d]),
                primary_closest: timing(0),
                primary_any: timing(1),
                random_closest: timing(2),
                random_any: timing(3),
                overhead_seconds: overhead,
                overhead_rays,
                hit_disagreements,
                addressed_arrays: crate::render::array_names(renderer.addressed_arrays()),
                texel_arrays: crate::render::array_names(renderer.texel_arrays()),
            });
        }
        Ok(results)
    }
}

fn primary_count(options: &BenchOptions) -> usize {
    options.primary_size as usize * options.primary_size as usize
}

/// Whether a hit record is a hit: closest hit writes `t ≥ 0`, any hit writes `t = 1`.
fn is_hit(hit: &HitItem, any_hit: bool) -> bool {
    if any_hit {
        hit.t > 0.0
    } else {
        hit.t >= 0.0
    }
}

fn count_hits(hits: &[HitItem], any_hit: bool) -> usize {
    hits.iter().filter(|h| is_hit(h, any_hit)).count()
}

fn disagreements(closest: &[HitItem], any: &[HitItem]) -> usize {
    closest
        .iter()
        .zip(any)
        .filter(|(c, a)| is_hit(c, false) != is_hit(a, true))
        .count()
}
