//! `luch bench`: measurements of the acceleration structure on real and generated meshes.
//!
//! Suite `grid` measures, for the Stanford bunny and dragon and for bumpy tori of 50 k, 200 k,
//! 800 k and 3.2 M triangles (up to [`BenchOptions::max_triangles`]): the grid's resolution,
//! references and bytes per triangle, its CPU build time, and closest-hit and any-hit rays per
//! second for primary rays (a pinhole camera framing the mesh) and random rays (origins uniform
//! in the mesh's bounds enlarged 1.5×, directions uniform on the sphere). Every timing is a
//! median over [`BenchOptions::repeat`] runs, taken round-robin over densities and batches after
//! one warm-up run per kernel (Mesa compiles a kernel on its first dispatch).
//!
//! Results and their analysis: docs/BENCHMARKS.md.
//!
//! Ray timings are host wall-clock times of [`Renderer::intersect`], which include the upload of
//! the rays and the readback of the hits. Each renderer also times a batch of rays that miss the
//! top-level grid at once, which costs the same transfers and almost no traversal; the report
//! keeps that overhead and a "net" rate with it subtracted.
//!
//! A sweep (`grid-density=1,2,4`) reruns everything per grid density λ and adds summary tables,
//! λ against each rate, from which the best λ can be read.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use glam::Vec3;

use crate::accel::{Grid, Triangles, DEFAULT_DENSITY};
use crate::gpu::{HitItem, RayItem};
use crate::render::{CameraBasis, RenderOptions, Renderer};
use crate::scene::{Camera, FovAxis, Mesh, Scene};
use crate::vk::{Context, ContextDesc, DeviceSelector, Validation};
use crate::{Error, Result};

/// The suites [`run`] knows.
pub const SUITES: [&str; 1] = ["grid"];

/// The sweep key for the grid density λ.
pub const SWEEP_GRID_DENSITY: &str = "grid-density";

/// Triangles of the smallest generated mesh; each next one has four times as many.
pub const PROCEDURAL_BASE_TRIANGLES: usize = 50_000;

/// Default bound on the generated meshes' triangle count: 50 k, 200 k, 800 k and 3.2 M.
pub const DEFAULT_MAX_TRIANGLES: usize = 3_200_000;

/// Field of view of the primary rays' camera.
const CAMERA_FOV_DEGREES: f32 = 45.0;

/// The meshes of the suite that are read from files, under [`BenchOptions::mesh_dir`].
const FILE_MESHES: [(&str, &str); 2] = [("bunny", "bunny.obj"), ("dragon", "dragon.obj.gz")];

/// What to measure and how often.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// The suite: `grid`.
    pub suite: String,
    /// Timed runs per measurement (after the warm-up); medians are over these.
    pub repeat: usize,
    /// Parameters to sweep, as `(key, values)`; only `grid-density` (λ values) is known.
    /// Without it the suite runs once at [`DEFAULT_DENSITY`].
    pub sweep: Vec<(String, Vec<String>)>,
    /// Largest generated mesh, in triangles (the bunny and the dragon are always measured).
    pub max_triangles: usize,
    /// Primary rays are a `primary_size × primary_size` camera image.
    pub primary_size: u32,
    /// Random rays per measurement.
    pub random_rays: usize,
    /// Where `bunny.obj` and `dragon.obj.gz` are.
    pub mesh_dir: PathBuf,
    pub device: DeviceSelector,
    pub validation: Validation,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            suite: "grid".into(),
            repeat: 5,
            sweep: Vec::new(),
            max_triangles: DEFAULT_MAX_TRIANGLES,
            primary_size: 512,
            random_rays: 1 << 18,
            mesh_dir: PathBuf::from("scenes/meshes"),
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

/// Median, minimum and maximum of repeated measurements.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

impl Summary {
    /// The summary of `samples`; all zero when there are none.
    pub fn of(samples: &[f64]) -> Summary {
        let mut sorted = samples.to_vec();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        if n == 0 {
            return Summary::default();
        }
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        Summary {
            median,
            min: sorted[0],
            max: sorted[n - 1],
        }
    }
}

/// One kernel over one batch of rays.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RayTiming {
    pub rays: usize,
    /// Rays that hit something.
    pub hits: usize,
    /// Wall-clock seconds of `Renderer::intersect`, transfers included.
    pub seconds: Summary,
    /// Median seconds less the renderer's median transfer overhead (scaled to this batch);
    /// `None` when that is not positive (batches too small to tell).
    pub net_seconds: Option<f64>,
}

impl RayTiming {
    /// Million rays per second of median wall-clock time.
    pub fn mrays_per_second(&self) -> f64 {
        self.rays as f64 / self.seconds.median.max(1e-12) * 1e-6
    }

    /// Percentage of the rays that hit something.
    pub fn hit_percent(&self) -> f64 {
        100.0 * self.hits as f64 / self.rays.max(1) as f64
    }

    /// Million rays per second of median time net of the transfer overhead.
    pub fn net_mrays_per_second(&self) -> Option<f64> {
        self.net_seconds.map(|s| self.rays as f64 / s * 1e-6)
    }
}

/// Everything measured on one mesh at one density.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshResult {
    pub name: String,
    pub triangles: usize,
    pub resolution: [u32; 3],
    pub cells: usize,
    pub empty_cells: usize,
    pub references: usize,
    /// Bytes of the mesh's grid (cells and references).
    pub grid_bytes: usize,
    /// Bytes of all scene geometry uploaded: vertices, normals, triangles, grids, objects.
    pub geometry_bytes: usize,
    /// CPU build of the mesh's grid, seconds.
    pub build_seconds: Summary,
    pub primary_closest: RayTiming,
    pub primary_any: RayTiming,
    pub random_closest: RayTiming,
    pub random_any: RayTiming,
    /// Wall-clock seconds of a batch of `overhead_rays` rays that miss everything.
    pub overhead_seconds: Summary,
    pub overhead_rays: usize,
    /// Rays on which the closest-hit and any-hit kernels disagree about hitting anything.
    pub hit_disagreements: usize,
}

impl MeshResult {
    /// Grid references per triangle.
    pub fn references_per_triangle(&self) -> f64 {
        self.references as f64 / self.triangles.max(1) as f64
    }

    /// Bytes of the mesh's grid per triangle.
    pub fn grid_bytes_per_triangle(&self) -> f64 {
        self.grid_bytes as f64 / self.triangles.max(1) as f64
    }

    /// Bytes of all uploaded geometry per triangle.
    pub fn geometry_bytes_per_triangle(&self) -> f64 {
        self.geometry_bytes as f64 / self.triangles.max(1) as f64
    }
}

/// The suite at one grid density.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DensityRun {
    pub density: f32,
    pub meshes: Vec<MeshResult>,
}

/// What [`run`] measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BenchReport {
    pub suite: String,
    pub device: String,
    pub driver: String,
    pub repeat: usize,
    pub primary_size: u32,
    pub random_rays: usize,
    /// One per swept density, in the order given.
    pub runs: Vec<DensityRun>,
    /// Validation-layer messages (only with validation on); empty when all was well.
    pub validation_messages: Vec<String>,
}

/// Runs a suite.
///
/// Options are checked before any device work: a repeat of 0, an unknown suite or sweep key, a
/// repeated key, or a λ that is not a positive number is [`Error::InvalidArgument`].
pub fn run(options: &BenchOptions) -> Result<BenchReport> {
    let densities = check(options)?;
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
        runs: densities
            .iter()
            .map(|&density| DensityRun {
                density,
                meshes: Vec::new(),
            })
            .collect(),
        validation_messages: Vec::new(),
    };
    for (name, source) in mesh_list(options) {
        let mesh = match source {
            MeshSource::File(path) => Mesh::load(&path)?,
            MeshSource::Torus(triangles) => torus(triangles),
        };
        let seed = 0x9e37_79b9_7f4a_7c15u64 ^ mesh.triangles.len() as u64;
        let bench = MeshBench::new(&name, mesh, options, seed);
        let started = Instant::now();
        let results = bench.measure(&context, &densities, options.repeat)?;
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

/// Checks the options; returns the densities to run.
fn check(options: &BenchOptions) -> Result<Vec<f32>> {
    let invalid = |what, msg: String| Error::InvalidArgument { what, msg };
    if !SUITES.contains(&options.suite.as_str()) {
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
    let mut densities = None;
    for (key, values) in &options.sweep {
        if key != SWEEP_GRID_DENSITY {
            return Err(invalid(
                "bench sweep",
                format!("unknown key {key:?}; known keys: {SWEEP_GRID_DENSITY}"),
            ));
        }
        if densities.is_some() {
            return Err(invalid("bench sweep", format!("{key} given twice")));
        }
        if values.is_empty() {
            return Err(invalid("bench sweep", format!("{key} has no values")));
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
    Ok(densities.unwrap_or_else(|| vec![DEFAULT_DENSITY]))
}

enum MeshSource {
    File(PathBuf),
    Torus(usize),
}

/// The suite's meshes: the file meshes, then tori from 50 k triangles growing ×4 up to
/// `max_triangles` (one torus of `max_triangles` when that is below 50 k).
fn mesh_list(options: &BenchOptions) -> Vec<(String, MeshSource)> {
    let mut list: Vec<(String, MeshSource)> = FILE_MESHES
        .iter()
        .map(|(name, file)| {
            (
                name.to_string(),
                MeshSource::File(options.mesh_dir.join(file)),
            )
        })
        .collect();
    let mut size = PROCEDURAL_BASE_TRIANGLES.min(options.max_triangles);
    while size <= options.max_triangles {
        list.push((
            format!("torus-{}", short_count(size)),
            MeshSource::Torus(size),
        ));
        size *= 4;
    }
    list
}

/// `50000` → `50k`, `3200000` → `3.2M`.
fn short_count(n: usize) -> String {
    let trim = |x: f64| {
        let s = format!("{x:.1}");
        s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
    };
    if n >= 1_000_000 {
        format!("{}M", trim(n as f64 / 1e6))
    } else if n >= 1_000 {
        format!("{}k", trim(n as f64 / 1e3))
    } else {
        n.to_string()
    }
}

/// A bumpy torus around the z axis with about `triangles` triangles (exactly `2 · nu · nv`, with
/// `nu = 2 nv` segments around the ring and `nv` around the tube), major radius 1, tube radius
/// 0.35 modulated by ±15 %: a smooth, closed, evenly tessellated surface whose triangle count
/// can be scaled freely.
pub fn torus(triangles: usize) -> Mesh {
    let nv = ((triangles as f64 / 4.0).sqrt().round() as usize).max(2);
    let nu = 2 * nv;
    let tau = std::f32::consts::TAU;
    let mut positions = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        let u = tau * i as f32 / nu as f32;
        for j in 0..nv {
            let v = tau * j as f32 / nv as f32;
            let tube = 0.35 * (1.0 + 0.15 * (7.0 * u).sin() * (5.0 * v).sin());
            let ring = 1.0 + tube * v.cos();
            positions.push(Vec3::new(ring * u.cos(), ring * u.sin(), tube * v.sin()));
        }
    }
    let index = |i: usize, j: usize| ((i % nu) * nv + j % nv) as u32;
    let mut tris = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (
                index(i, j),
                index(i + 1, j),
                index(i + 1, j + 1),
                index(i, j + 1),
            );
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    Mesh {
        positions,
        normals: Vec::new(),
        triangles: tris,
        triangle_materials: Vec::new(),
        materials: Vec::new(),
        material_names: Vec::new(),
        degenerate_triangles: 0,
    }
}

/// A deterministic generator (xorshift64*, Vigna 2016), so the rays are the same on every run.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform on the unit sphere.
    fn direction(&mut self) -> Vec3 {
        let z = 2.0 * self.unit() - 1.0;
        let phi = std::f32::consts::TAU * self.unit();
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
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

    /// Measures the mesh at every density. Repeats are taken round-robin over densities and
    /// batches, so that a slow spell of a shared machine falls on all of them alike.
    fn measure(
        &self,
        context: &Arc<Context>,
        densities: &[f32],
        repeat: usize,
    ) -> Result<Vec<MeshResult>> {
        let mesh = self.mesh();
        let triangles = Triangles {
            positions: &mesh.positions,
            triangles: &mesh.triangles,
        };
        let mut build = vec![Vec::with_capacity(repeat); densities.len()];
        let mut grids = vec![None; densities.len()];
        for _ in 0..repeat {
            for (d, &density) in densities.iter().enumerate() {
                let (grid, stats) = Grid::build(&triangles, density);
                build[d].push(stats.build_seconds);
                grids[d] = Some((grid.resolution, stats));
            }
        }
        let batch = self.primary.len().max(self.random.len()).max(1) as u32;
        let renderers = densities
            .iter()
            .map(|&density| {
                Renderer::new(
                    context,
                    &self.scene,
                    RenderOptions {
                        grid_density: Some(density),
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
        let mut seconds = vec![vec![Vec::with_capacity(repeat); batches.len()]; densities.len()];
        let mut hits: Vec<Vec<Vec<HitItem>>> =
            vec![vec![Vec::new(); batches.len()]; densities.len()];
        for _ in 0..repeat {
            for (d, renderer) in renderers.iter().enumerate() {
                for (k, &(rays, any_hit)) in batches.iter().enumerate() {
                    let started = Instant::now();
                    hits[d][k] = renderer.intersect(rays, any_hit)?;
                    seconds[d][k].push(started.elapsed().as_secs_f64());
                }
            }
        }
        let mut results = Vec::with_capacity(densities.len());
        for (d, renderer) in renderers.iter().enumerate() {
            let Some((resolution, stats)) = grids[d].take() else {
                return Err(Error::InvalidArgument {
                    what: "bench repeat",
                    msg: "must be at least 1".into(),
                });
            };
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
                }
            };
            let hit_disagreements =
                disagreements(&hits[d][0], &hits[d][1]) + disagreements(&hits[d][2], &hits[d][3]);
            results.push(MeshResult {
                name: self.name.clone(),
                triangles: mesh.triangles.len(),
                resolution,
                cells: resolution.iter().map(|&n| n as usize).product(),
                empty_cells: stats.empty_cells,
                references: stats.references,
                grid_bytes: stats.bytes,
                geometry_bytes: renderer.geometry_bytes(),
                build_seconds: Summary::of(&build[d]),
                primary_closest: timing(0),
                primary_any: timing(1),
                random_closest: timing(2),
                random_any: timing(3),
                overhead_seconds: overhead,
                overhead_rays,
                hit_disagreements,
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

impl BenchReport {
    /// Human-readable tables (Markdown): one per density, then — for a sweep — λ against each
    /// rate per mesh.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "suite {} on {} ({}); medians of {} runs; {}×{} primary and {} random rays per batch",
            self.suite,
            self.device,
            self.driver,
            self.repeat,
            self.primary_size,
            self.primary_size,
            self.random_rays
        );
        let _ = writeln!(
            out,
            "Mrays/s are wall-clock, uploads and readback included; in brackets, net of the \
             transfer overhead (the time of a batch that misses everything). hit % p/r: \
             primary and random rays that hit the mesh."
        );
        for run in &self.runs {
            let _ = writeln!(out, "\n### grid density λ = {}\n", run.density);
            let headers = [
                "mesh",
                "triangles",
                "grid",
                "refs/tri",
                "grid B/tri",
                "total B/tri",
                "build ms",
                "closest primary",
                "any primary",
                "closest random",
                "any random",
                "hit % p/r",
                "overhead ms",
            ];
            let rows: Vec<Vec<String>> = run
                .meshes
                .iter()
                .map(|m| {
                    let [x, y, z] = m.resolution;
                    vec![
                        m.name.clone(),
                        m.triangles.to_string(),
                        format!("{x}×{y}×{z}"),
                        format!("{:.2}", m.references_per_triangle()),
                        format!("{:.1}", m.grid_bytes_per_triangle()),
                        format!("{:.1}", m.geometry_bytes_per_triangle()),
                        format!("{:.1}", m.build_seconds.median * 1e3),
                        rate(&m.primary_closest),
                        rate(&m.primary_any),
                        rate(&m.random_closest),
                        rate(&m.random_any),
                        format!(
                            "{:.0}/{:.0}",
                            m.primary_closest.hit_percent(),
                            m.random_closest.hit_percent()
                        ),
                        format!("{:.1}", m.overhead_seconds.median * 1e3),
                    ]
                })
                .collect();
            out += &markdown_table(&headers, &rows);
            for m in &run.meshes {
                if m.hit_disagreements > 0 {
                    let _ = writeln!(
                        out,
                        "warning: {}: closest hit and any hit disagree on {} rays",
                        m.name, m.hit_disagreements
                    );
                }
            }
        }
        if self.runs.len() > 1 {
            type Metric = fn(&MeshResult) -> String;
            let metrics: [(&str, Metric); 6] = [
                ("closest-hit Mrays/s, random rays", |m| {
                    rate(&m.random_closest)
                }),
                ("any-hit Mrays/s, random rays", |m| rate(&m.random_any)),
                ("closest-hit Mrays/s, primary rays", |m| {
                    rate(&m.primary_closest)
                }),
                ("any-hit Mrays/s, primary rays", |m| rate(&m.primary_any)),
                ("build ms", |m| {
                    format!("{:.1}", m.build_seconds.median * 1e3)
                }),
                ("total bytes per triangle", |m| {
                    format!("{:.1}", m.geometry_bytes_per_triangle())
                }),
            ];
            for (title, metric) in metrics {
                let _ = writeln!(out, "\n### λ vs {title}\n");
                let mut headers = vec!["mesh".to_string()];
                headers.extend(self.runs.iter().map(|r| format!("λ={}", r.density)));
                let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
                let rows: Vec<Vec<String>> = (0..self.runs[0].meshes.len())
                    .map(|i| {
                        let mut row = vec![self.runs[0].meshes[i].name.clone()];
                        row.extend(
                            self.runs
                                .iter()
                                .map(|r| r.meshes.get(i).map(metric).unwrap_or_default()),
                        );
                        row
                    })
                    .collect();
                out += &markdown_table(&headers, &rows);
            }
        }
        if !self.validation_messages.is_empty() {
            let _ = writeln!(
                out,
                "\nwarning: {} validation message(s); first: {}",
                self.validation_messages.len(),
                self.validation_messages[0]
            );
        }
        out
    }

    /// The report as JSON (times in seconds, rates in million rays per second).
    pub fn json(&self) -> String {
        let mut out = String::new();
        let _ = write!(
            out,
            "{{\"suite\":{},\"device\":{},\"driver\":{},\"repeat\":{},\"primary_size\":{},\
             \"random_rays\":{},\"timing\":\"wall-clock seconds of Renderer::intersect, \
             transfers included\",\"runs\":[",
            json_string(&self.suite),
            json_string(&self.device),
            json_string(&self.driver),
            self.repeat,
            self.primary_size,
            self.random_rays
        );
        for (r, run) in self.runs.iter().enumerate() {
            if r > 0 {
                out.push(',');
            }
            let _ = write!(
                out,
                "{{\"grid_density\":{},\"meshes\":[",
                json_number(f64::from(run.density))
            );
            for (i, m) in run.meshes.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                let [x, y, z] = m.resolution;
                let _ = write!(
                    out,
                    "{{\"name\":{},\"triangles\":{},\"resolution\":[{x},{y},{z}],\"cells\":{},\
                     \"empty_cells\":{},\"references\":{},\"references_per_triangle\":{},\
                     \"grid_bytes\":{},\"grid_bytes_per_triangle\":{},\"geometry_bytes\":{},\
                     \"geometry_bytes_per_triangle\":{},\"build_seconds\":{},\
                     \"primary_closest\":{},\"primary_any\":{},\"random_closest\":{},\
                     \"random_any\":{},\"overhead_rays\":{},\"overhead_seconds\":{},\
                     \"hit_disagreements\":{}}}",
                    json_string(&m.name),
                    m.triangles,
                    m.cells,
                    m.empty_cells,
                    m.references,
                    json_number(m.references_per_triangle()),
                    m.grid_bytes,
                    json_number(m.grid_bytes_per_triangle()),
                    m.geometry_bytes,
                    json_number(m.geometry_bytes_per_triangle()),
                    json_summary(&m.build_seconds),
                    json_timing(&m.primary_closest),
                    json_timing(&m.primary_any),
                    json_timing(&m.random_closest),
                    json_timing(&m.random_any),
                    m.overhead_rays,
                    json_summary(&m.overhead_seconds),
                    m.hit_disagreements
                );
            }
            out += "]}";
        }
        out += "],\"validation_messages\":[";
        let messages: Vec<String> = self
            .validation_messages
            .iter()
            .map(|m| json_string(m))
            .collect();
        out += &messages.join(",");
        out += "]}";
        out
    }
}

/// `wall (net)` Mrays/s.
fn rate(t: &RayTiming) -> String {
    match t.net_mrays_per_second() {
        Some(net) => format!("{:.2} ({:.2})", t.mrays_per_second(), net),
        None => format!("{:.2} (–)", t.mrays_per_second()),
    }
}

/// A Markdown table with padded columns: the first left-aligned, the rest right-aligned.
fn markdown_table(headers: &[&str], rows: &[Vec<String>]) -> String {
    let columns = headers.len();
    let width = |i: usize| {
        rows.iter()
            .filter_map(|r| r.get(i))
            .map(|c| c.chars().count())
            .chain([headers[i].chars().count(), 3])
            .max()
            .unwrap_or(3)
    };
    let widths: Vec<usize> = (0..columns).map(width).collect();
    let line = |cells: &mut dyn Iterator<Item = String>| {
        let mut s = String::from("|");
        for (i, cell) in cells.enumerate() {
            let pad = widths[i].saturating_sub(cell.chars().count());
            let fill = " ".repeat(pad);
            if i == 0 {
                let _ = write!(s, " {cell}{fill} |");
            } else {
                let _ = write!(s, " {fill}{cell} |");
            }
        }
        s.push('\n');
        s
    };
    let mut out = line(&mut headers.iter().map(|h| h.to_string()));
    out += &line(&mut widths.iter().enumerate().map(|(i, &w)| {
        if i == 0 {
            format!(":{}", "-".repeat(w - 1))
        } else {
            format!("{}:", "-".repeat(w - 1))
        }
    }));
    for row in rows {
        out += &line(&mut (0..columns).map(|i| row.get(i).cloned().unwrap_or_default()));
    }
    out
}

fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out += "\\\"",
            '\\' => out += "\\\\",
            '\n' => out += "\\n",
            '\r' => out += "\\r",
            '\t' => out += "\\t",
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A finite number as JSON (Rust's `Display` never uses exponents); `null` otherwise.
fn json_number(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        "null".into()
    }
}

fn json_summary(s: &Summary) -> String {
    format!(
        "{{\"median\":{},\"min\":{},\"max\":{}}}",
        json_number(s.median),
        json_number(s.min),
        json_number(s.max)
    )
}

fn json_timing(t: &RayTiming) -> String {
    format!(
        "{{\"rays\":{},\"hits\":{},\"seconds\":{},\"mrays_per_second\":{},\"net_seconds\":{},\
         \"net_mrays_per_second\":{}}}",
        t.rays,
        t.hits,
        json_summary(&t.seconds),
        json_number(t.mrays_per_second()),
        t.net_seconds.map_or("null".into(), json_number),
        t.net_mrays_per_second().map_or("null".into(), json_number)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> BenchOptions {
        BenchOptions {
            repeat: 1,
            max_triangles: 20_000,
            primary_size: 64,
            random_rays: 4096,
            validation: Validation::IfInstalled,
            ..Default::default()
        }
    }

    fn invalid(options: &BenchOptions) -> String {
        match check(options) {
            Err(e @ Error::InvalidArgument { .. }) => e.to_string(),
            other => panic!("expected InvalidArgument, got {other:?}"),
        }
    }

    #[test]
    fn bad_options_are_invalid_arguments() {
        let o = options();
        assert!(invalid(&BenchOptions {
            repeat: 0,
            ..o.clone()
        })
        .contains("repeat"));
        let suite = invalid(&BenchOptions {
            suite: "bvh".into(),
            ..o.clone()
        });
        assert!(
            suite.contains("\"bvh\"") && suite.contains("grid"),
            "{suite}"
        );
        let key = invalid(&BenchOptions {
            sweep: vec![("cell-size".into(), vec!["1".into()])],
            ..o.clone()
        });
        assert!(key.contains("cell-size"), "{key}");
        for bad in ["two", "0", "-1", "NaN", "inf", ""] {
            let msg = invalid(&BenchOptions {
                sweep: vec![(SWEEP_GRID_DENSITY.into(), vec!["1".into(), bad.into()])],
                ..o.clone()
            });
            assert!(msg.contains("grid density"), "{msg}");
        }
        let twice = invalid(&BenchOptions {
            sweep: vec![
                (SWEEP_GRID_DENSITY.into(), vec!["1".into()]),
                (SWEEP_GRID_DENSITY.into(), vec!["2".into()]),
            ],
            ..o.clone()
        });
        assert!(twice.contains("twice"), "{twice}");
        assert!(parse_sweep("grid-density").is_err());
        assert_eq!(
            parse_sweep("grid-density=1, 2").ok(),
            Some(("grid-density".to_string(), vec!["1".into(), "2".into()]))
        );
        assert_eq!(check(&o).ok(), Some(vec![DEFAULT_DENSITY]));
    }

    #[test]
    fn summary_is_median_min_max() {
        let s = Summary::of(&[3.0, 1.0, 2.0]);
        assert_eq!((s.median, s.min, s.max), (2.0, 1.0, 3.0));
        assert_eq!(Summary::of(&[4.0, 1.0, 2.0, 3.0]).median, 2.5);
        assert_eq!(Summary::of(&[]), Summary::default());
    }

    #[test]
    fn torus_is_closed_and_sized() {
        for n in [50_000, 200_000, 20_000] {
            let t = torus(n);
            let got = t.triangles.len() as f64;
            assert!((got / n as f64 - 1.0).abs() < 0.02, "{n}: {got}");
            // Closed: every edge is shared by exactly two triangles, in opposite directions.
            let mut edges = std::collections::HashMap::new();
            for tri in &t.triangles {
                for k in 0..3 {
                    *edges.entry((tri[k], tri[(k + 1) % 3])).or_insert(0) += 1;
                }
            }
            assert!(edges
                .iter()
                .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1)));
        }
        assert_eq!(short_count(3_200_000), "3.2M");
        assert_eq!(short_count(50_000), "50k");
        let names: Vec<String> = mesh_list(&BenchOptions::default())
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        assert_eq!(
            names,
            [
                "bunny",
                "dragon",
                "torus-50k",
                "torus-200k",
                "torus-800k",
                "torus-3.2M"
            ]
        );
    }

    #[test]
    fn json_strings_are_escaped() {
        assert_eq!(json_string("a\"b\\c\n\u{1}"), "\"a\\\"b\\\\c\\n\\u0001\"");
        assert_eq!(json_number(f64::NAN), "null");
        assert_eq!(json_number(1e-7), "0.0000001");
    }

    #[test]
    fn smoke_run_reports_positive_numbers() {
        let options = BenchOptions {
            sweep: vec![(SWEEP_GRID_DENSITY.into(), vec!["1".into(), "3".into()])],
            ..options()
        };
        let report = match run(&options) {
            Ok(r) => r,
            Err(e @ (Error::NoLoader { .. } | Error::NoDevice { .. }))
                if std::env::var("CI").as_deref() != Ok("true") =>
            {
                eprintln!("note: no Vulkan device, bench smoke test skipped: {e}");
                return;
            }
            Err(e) => panic!("bench: {e}"),
        };
        assert!(
            report.validation_messages.is_empty(),
            "{:?}",
            report.validation_messages
        );
        assert_eq!(report.runs.len(), 2);
        for run in &report.runs {
            let names: Vec<&str> = run.meshes.iter().map(|m| m.name.as_str()).collect();
            assert_eq!(names, ["bunny", "dragon", "torus-20k"]);
            for m in &run.meshes {
                assert!(m.triangles > 0 && m.references >= m.triangles, "{m:?}");
                assert!(m.grid_bytes > 0 && m.geometry_bytes > m.grid_bytes, "{m:?}");
                assert!(m.build_seconds.median > 0.0, "{m:?}");
                assert_eq!(m.hit_disagreements, 0, "{m:?}");
                for t in [
                    &m.primary_closest,
                    &m.primary_any,
                    &m.random_closest,
                    &m.random_any,
                ] {
                    assert!(t.seconds.min > 0.0 && t.mrays_per_second() > 0.0, "{m:?}");
                    assert!(t.hits > 0 && t.hits < t.rays, "{}: {t:?}", m.name);
                }
            }
        }
        let json = report.json();
        assert!(json.starts_with('{') && json.ends_with('}'));
        for key in [
            "\"suite\"",
            "\"device\"",
            "\"runs\"",
            "\"grid_density\"",
            "\"grid_bytes_per_triangle\"",
            "\"build_seconds\"",
            "\"random_closest\"",
            "\"mrays_per_second\"",
        ] {
            assert!(json.contains(key), "{key} missing from {json}");
        }
        let table = report.table();
        eprintln!("{table}");
        assert!(
            table.contains("λ vs closest-hit Mrays/s, random rays"),
            "{table}"
        );
        assert!(table.contains("torus-20k"), "{table}");
    }
}
