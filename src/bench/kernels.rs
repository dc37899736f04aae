//! Suite `kernels`: a ladder of kernels, each adding one cost to the last, timed alone over the
//! same rays so that the rungs can be read side by side:
//!
//! - `empty`: a dispatch over the ray queue that does nothing per ray;
//! - `ray load/store`: each ray read from its queue and a hit record written;
//! - `geometry loads`: the loads of eight triangle tests (indices, then three positions) at
//!   pseudo-random triangles, through descriptor bindings and by device address;
//! - `grid walk`: closest_hit's two-level 3D-DDA without primitive tests, both load paths, and
//!   the DDA steps alone (no cell or reference loads);
//! - `closest_hit`: the whole kernel, both load paths;
//! - `shade`: the first bounce of `whitted_1080p` (its first 2^20 camera rays, or
//!   [`BenchOptions::random_rays`] if fewer) with per-ray atomics, with workgroup atomics,
//!   without statistics, without film adds, and with the float film where the device has float
//!   atomics.
//!
//! The geometry rungs run on the Stanford bunny's primary and random rays (as in suite `grid`).
//! GPU times come from timestamp queries around the one dispatch; medians over
//! [`BenchOptions::repeat`] runs taken round-robin over the rungs after one warm-up each.

use std::sync::Arc;

use super::report::validation_note;
use super::schema;
use super::{BenchOptions, MeshBench, Summary};
use crate::gpu::{HitItem, RayItem};
use crate::render::{FilmAtomics, GeometryAccess, Probe, ProbeKernel, RenderOptions, Renderer};
use crate::scene::{Mesh, Scene};
use crate::vk::{Context, ContextDesc};
use crate::{Error, Result};

/// The scene of the shade rungs, in [`BenchOptions::scenes_dir`].
const SHADE_SCENE: &str = "whitted_1080p.toml";

/// Most camera rays of the shade rungs: the scene's first pixels, as many as
/// [`BenchOptions::random_rays`] up to this.
const SHADE_RAYS: usize = 1 << 20;

/// One rung measured on one set of rays.
#[derive(Clone, Debug, PartialEq)]
pub struct Rung {
    /// What the rung runs, e.g. `grid walk (address)`.
    pub name: String,
    /// The SPIR-V kernel timed.
    pub kernel: String,
    /// The rays it ran on, e.g. `bunny primary`.
    pub rays_name: String,
    pub rays: usize,
    pub gpu_seconds: Summary,
}

impl Rung {
    /// Million rays per second of GPU time.
    pub fn mrays_per_second(&self) -> f64 {
        if self.gpu_seconds.median > 0.0 {
            self.rays as f64 / self.gpu_seconds.median * 1e-6
        } else {
            0.0
        }
    }
}

/// What the kernels suite measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KernelReport {
    pub device: String,
    pub driver: String,
    pub repeat: usize,
    pub rungs: Vec<Rung>,
    pub validation_messages: Vec<String>,
}

/// A rung before it is measured.
struct Plan<'a> {
    name: String,
    renderer: &'a Renderer,
    kernel: ProbeKernel,
    kernel_name: String,
    rays_name: &'static str,
    rays: &'a [RayItem],
    hits: Option<&'a [HitItem]>,
    parameter: u32,
}

/// Runs suite `kernels`.
pub fn run(options: &BenchOptions) -> Result<KernelReport> {
    if options.repeat == 0 {
        return Err(Error::InvalidArgument {
            what: "bench repeat",
            msg: "must be at least 1".into(),
        });
    }
    if let Some((key, _)) = options.sweep.first() {
        return Err(Error::InvalidArgument {
            what: "bench sweep",
            msg: format!("suite kernels has no sweep keys (got {key:?}); it runs every rung"),
        });
    }
    let bunny = Mesh::load(&options.mesh_dir.join("bunny.obj"))?;
    let triangles = bunny.triangles.len() as u32;
    let mesh = MeshBench::new("bunny", bunny, options, 0x9e37_79b9_7f4a_7c15);
    let mut whitted = Scene::load(&options.scenes_dir.join(SHADE_SCENE))?;
    let context = Arc::new(Context::new(&ContextDesc {
        device: options.device.clone(),
        validation: options.validation,
    })?);
    let batch = mesh.primary.len().max(mesh.random.len()) as u32;
    let geometry = Renderer::new(
        &context,
        &mesh.scene,
        RenderOptions {
            ray_capacity: Some(batch),
            geometry_access: GeometryAccess::Descriptor,
            ..Default::default()
        },
    )?;
    // The shade rungs need the first bounce's rays and their hits, and room for what they spawn.
    whitted.render.max_depth = whitted.render.max_depth.max(1);
    let shade_rays = options.random_rays.clamp(1, SHADE_RAYS);
    let float_film = context.float_atomics;
    let shade_renderers = [FilmAtomics::FixedPoint, FilmAtomics::Float]
        .into_iter()
        .filter(|&film| film == FilmAtomics::FixedPoint || float_film)
        .map(|film| {
            Renderer::new(
                &context,
                &whitted,
                RenderOptions {
                    film,
                    ray_capacity: Some(2 * shade_rays as u32),
                    shadow_capacity: Some(shade_rays as u32 * whitted.lights.len().max(1) as u32),
                    ..Default::default()
                },
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let mut camera = shade_renderers[0].camera_rays()?;
    camera.truncate(shade_rays);
    let camera_hits = shade_renderers[0].intersect(&camera, false)?;

    let mut plans = Vec::new();
    for (rays_name, rays) in [
        ("bunny primary", mesh.primary.as_slice()),
        ("bunny random", mesh.random.as_slice()),
    ] {
        let mut add = |name: &str, kernel: &str, addressed: bool| -> Result<()> {
            plans.push(Plan {
                name: name.to_string(),
                kernel: geometry.probe_kernel(
                    kernel,
                    Probe {
                        force_addressed: addressed,
                        ..Default::default()
                    },
                )?,
                kernel_name: kernel.to_string(),
                renderer: &geometry,
                rays_name,
                rays,
                hits: None,
                parameter: triangles,
            });
            Ok(())
        };
        add("empty", "bench_empty", false)?;
        add("ray load/store", "bench_rays", false)?;
        add("geometry loads (descriptor)", "bench_geometry_loads", false)?;
        add("geometry loads (address)", "bench_geometry_loads", true)?;
        add("grid walk (descriptor)", "bench_grid_walk", false)?;
        add(
            "grid walk, DDA only (descriptor)",
            "bench_grid_walk_dda",
            false,
        )?;
        add("grid walk (address)", "bench_grid_walk", true)?;
        add("closest_hit (descriptor)", "closest_hit", false)?;
        add("closest_hit (address)", "closest_hit", true)?;
    }
    let per_workgroup = Probe {
        workgroup_tallies: true,
        ..Default::default()
    };
    let shade_rungs = [
        ("closest_hit", "closest_hit", Probe::default()),
        ("shade", "shade", Probe::default()),
        ("shade, workgroup atomics", "shade", per_workgroup),
        (
            "shade without statistics",
            "shade_no_stats",
            Probe::default(),
        ),
        ("shade without film adds", "shade_no_film", Probe::default()),
    ];
    let float_rung = ("shade (float film)", "shade_float_film", Probe::default());
    let shade_plans = shade_rungs
        .iter()
        .map(|&rung| (&shade_renderers[0], rung))
        .chain(shade_renderers.get(1).map(|r| (r, float_rung)));
    for (renderer, (name, kernel, probe)) in shade_plans {
        plans.push(Plan {
            name: name.to_string(),
            kernel: renderer.probe_kernel(kernel, probe)?,
            kernel_name: kernel.to_string(),
            renderer,
            rays_name: "whitted_1080p camera",
            rays: &camera,
            hits: (kernel != "closest_hit").then_some(camera_hits.as_slice()),
            parameter: 0,
        });
    }

    let time = |p: &Plan| -> Result<f64> {
        p.renderer
            .time_kernel(&p.kernel, p.rays, p.hits, p.parameter)?
            .ok_or_else(|| Error::Unsupported {
                device: context.info.name.clone(),
                msg: "no timestamp queries on the compute queue; suite kernels needs them".into(),
            })
    };
    for p in &plans {
        time(p)?;
    }
    let mut samples = vec![Vec::with_capacity(options.repeat); plans.len()];
    for _ in 0..options.repeat {
        for (p, s) in plans.iter().zip(&mut samples) {
            s.push(time(p)?);
        }
    }
    let rungs = plans
        .iter()
        .zip(&samples)
        .map(|(p, s)| Rung {
            name: p.name.clone(),
            kernel: p.kernel_name.clone(),
            rays_name: p.rays_name.to_string(),
            rays: p.rays.len(),
            gpu_seconds: Summary::of(s),
        })
        .collect();
    Ok(KernelReport {
        device: context.info.name.clone(),
        driver: context.info.driver.clone(),
        repeat: options.repeat,
        rungs,
        validation_messages: context.validation_messages(),
    })
}

impl KernelReport {
    /// One Markdown table per ray set.
    pub fn table(&self) -> String {
        let mut out = format!(
            "Suite kernels on {} ({}), GPU time of one dispatch, median (min–max) of {}\n",
            self.device, self.driver, self.repeat
        );
        let mut sets: Vec<&str> = Vec::new();
        for r in &self.rungs {
            if !sets.contains(&r.rays_name.as_str()) {
                sets.push(&r.rays_name);
            }
        }
        for set in sets {
            let rungs: Vec<&Rung> = self.rungs.iter().filter(|r| r.rays_name == set).collect();
            out += &format!(
                "\n### {set} ({} rays)\n\n| rung | kernel | GPU ms | Mrays/s |\n|---|---|---:|---:|\n",
                rungs.first().map_or(0, |r| r.rays)
            );
            for r in rungs {
                let s = &r.gpu_seconds;
                out += &format!(
                    "| {} | {} | {:.2} ({:.2}–{:.2}) | {:.2} |\n",
                    r.name,
                    r.kernel,
                    s.median * 1e3,
                    s.min * 1e3,
                    s.max * 1e3,
                    r.mrays_per_second()
                );
            }
        }
        out += &validation_note(&self.validation_messages);
        out
    }

    /// The report as it is written as JSON (times in seconds, rates in million rays per
    /// second).
    pub fn schema(&self) -> schema::KernelSuite {
        schema::KernelSuite {
            version: schema::BENCH_VERSION,
            device: self.device.clone(),
            driver: self.driver.clone(),
            repeat: self.repeat,
            timing: "GPU seconds of one dispatch from timestamp queries".to_string(),
            rungs: self
                .rungs
                .iter()
                .map(|r| schema::KernelRung {
                    name: r.name.clone(),
                    kernel: r.kernel.clone(),
                    rays_name: r.rays_name.clone(),
                    rays: r.rays,
                    gpu_seconds: r.gpu_seconds,
                    mrays_per_second: r.mrays_per_second(),
                })
                .collect(),
            validation_messages: self.validation_messages.clone(),
        }
    }
}
