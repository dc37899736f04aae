//! Suite `kernels`: a ladder of kernels, each adding one cost to the last, timed alone over the
//! same rays so that the rungs can be read side by side:
//!
//! - `empty`: a dispatch over the ray queue that does nothing per ray;
//! - `ray load/store`: each ray read from its queue and a hit record written;
//! - `slab test`: ray/box slab tests with the reciprocal direction computed once per ray — one
//!   against the bunny's bounds (the same box in every lane), one against the bounds of a
//!   pseudo-random triangle, and [`gpu::BENCH_BOXES`] of them (four BVH nodes' box pairs); each
//!   checked against the same tests on the CPU;
//! - `geometry loads`: the loads of [`gpu::BENCH_TRIANGLES`] triangle tests (indices, then
//!   three positions) at pseudo-random triangles, through descriptor bindings and by device
//!   address;
//! - `triangle tests`: as many watertight triangle tests — the ray's own closest triangle, then
//!   pseudo-random ones — in three layouts: indexed (both load paths), vertex triplets, and Woop's
//!   affine rows with his unit-triangle test. Triplets must find bit for bit the hits of indexed
//!   triangles and so must the address path; the Woop test the same triangles to its rounding;
//! - `ray stores`, `queue push`: each ray stored into the next queue at its own index, and at a
//!   slot taken by an atomicAdd on the queue's counter;
//! - `film stores`, `film adds`: three words per ray stored plainly, and added with uint
//!   (fixed-point) atomics or, where the device has them, float atomics;
//! - `grid walk`: closest_hit's two-level 3D-DDA without primitive tests, both load paths, and
//!   the DDA steps alone (no cell or reference loads);
//! - `closest_hit`: the whole kernel, both load paths;
//! - `shade`: the first bounce of `whitted_1080p` (camera rays of whole rows evenly spaced over
//!   its image, up to 2^20 or [`BenchOptions::random_rays`]) as it renders it; with every ray
//!   made a miss, and with the rays sorted by the object they hit (on SIMD hardware: whether
//!   skipped and coherent work is cheaper); with workgroup atomics; without statistics, without
//!   film adds, without queue atomics, without any atomics, without the light loop and without
//!   secondary rays (each removing one cost); and with the float film where the device has float
//!   atomics. The queue and film rungs run again on its rays.
//!
//! The geometry rungs run on the Stanford bunny's primary and random rays (as in suite `grid`).
//! The slab and triangle-layout rungs read bench data built here ([`kernel_data`]) from the
//! bunny, which lies in the shadow queue's binding ([`Renderer::write_probe_data`]).
//! GPU times come from timestamp queries around the one dispatch; medians over
//! [`BenchOptions::repeat`] runs taken round-robin over the rungs after one warm-up each, which
//! also gives the hit records that the checks compare. [`BenchOptions::rungs`] picks rungs by
//! name (for a profiler).
//!
//! [`kernel_data`]: super::kernel_data

use std::sync::Arc;

use super::kernel_data::{
    bench_data, exact_mismatches, slab_hits, sorted_by_object, spread_rows, woop_mismatches,
    WOOP_T_TOLERANCE, WOOP_UV_TOLERANCE,
};
use super::kernel_report::{Check, KernelReport, Rung};
use super::{BenchOptions, MeshBench, Summary};
use crate::gpu::{self, HitItem, RayItem, ShadowRay};
use crate::render::{
    FilmAtomics, GeometryAccess, Probe, ProbeArrays, ProbeKernel, RenderOptions, Renderer,
};
use crate::scene::{Mesh, Scene};
use crate::vk::{Context, ContextDesc};
use crate::{Error, Result};

/// The scene of the shade rungs, in [`BenchOptions::scenes_dir`].
const SHADE_SCENE: &str = "whitted_1080p.toml";

/// Most camera rays of the shade rungs: whole rows spread over the scene's image, as many as
/// [`BenchOptions::random_rays`] up to this.
const SHADE_RAYS: usize = 1 << 20;

/// The name under which a rung's records are checked against the CPU.
const CPU: &str = "CPU";

/// A rung before it is measured.
struct Plan<'a> {
    name: String,
    renderer: &'a Renderer,
    probe: Probe,
    kernel_name: String,
    rays_name: &'static str,
    rays: &'a [RayItem],
    hits: Option<&'a [HitItem]>,
    parameter: u32,
    reference: Option<Reference>,
}

/// What a rung's hit records must equal.
enum Reference {
    /// The CPU's records.
    Cpu(Vec<HitItem>),
    /// Those of the rung of this name on the same rays: exactly, or to the Woop test's rounding.
    Rung { name: String, exact: bool },
}

/// One rung to add: its name, kernel, the geometry arrays' path, and what its records must
/// equal.
struct Step {
    name: String,
    kernel: &'static str,
    arrays: ProbeArrays,
    reads_hits: bool,
    reference: Option<Reference>,
}

fn step(name: &str, kernel: &'static str) -> Step {
    Step {
        name: name.to_string(),
        kernel,
        arrays: ProbeArrays::Storage,
        reads_hits: false,
        reference: None,
    }
}

impl Step {
    fn addressed(self) -> Step {
        Step {
            arrays: ProbeArrays::Address,
            ..self
        }
    }

    fn texel(self) -> Step {
        Step {
            arrays: ProbeArrays::Texel,
            ..self
        }
    }

    fn reading_hits(self) -> Step {
        Step {
            reads_hits: true,
            ..self
        }
    }

    fn checked(self, reference: Reference) -> Step {
        Step {
            reference: Some(reference),
            ..self
        }
    }
}

fn same_as(name: &str, exact: bool) -> Reference {
    Reference::Rung {
        name: name.to_string(),
        exact,
    }
}

/// The queue and film rungs, which any renderer can run.
fn atomics_steps(float_atomics: bool) -> Vec<Step> {
    let mut steps = vec![
        step("ray stores", "bench_queue_push_plain"),
        step("queue push (atomic slot)", "bench_queue_push"),
        step("film stores", "bench_film_plain"),
        step("film adds (fixed point)", "bench_film"),
    ];
    if float_atomics {
        steps.push(step("film adds (float)", "bench_film_float"));
    }
    steps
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
    let data = bench_data(&bunny);
    let mesh = MeshBench::new("bunny", bunny, options, 0x9e37_79b9_7f4a_7c15);
    let mut whitted = Scene::load(&options.scenes_dir.join(SHADE_SCENE))?;
    let context = Arc::new(Context::new(&ContextDesc {
        device: options.device.clone(),
        validation: options.validation,
    })?);
    let batch = mesh.primary.len().max(mesh.random.len()) as u32;
    let data_bytes: &[u8] = bytemuck::cast_slice(&data);
    let shadow_room = data_bytes.len().div_ceil(std::mem::size_of::<ShadowRay>()) as u32;
    let geometry = Renderer::new(
        &context,
        &mesh.scene,
        RenderOptions {
            ray_capacity: Some(batch),
            shadow_capacity: Some(batch.max(shadow_room)),
            geometry_access: GeometryAccess::Descriptor,
            ..Default::default()
        },
    )?;
    geometry.write_probe_data(data_bytes)?;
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
    let camera = spread_rows(
        &shade_renderers[0].camera_rays()?,
        whitted.camera.width as usize,
        shade_rays,
    );
    let camera_hits = shade_renderers[0].intersect(&camera, false)?;
    let all_misses = vec![
        HitItem {
            t: -1.0,
            object: u32::MAX,
            ..Default::default()
        };
        camera.len()
    ];
    let (sorted_camera, sorted_hits) = sorted_by_object(&camera, &camera_hits);

    let bunny_sets = [
        ("bunny primary", mesh.primary.as_slice()),
        ("bunny random", mesh.random.as_slice()),
    ];
    let bunny_hits = bunny_sets
        .iter()
        .map(|(_, rays)| geometry.intersect(rays, false))
        .collect::<Result<Vec<_>>>()?;
    let mut plans = Vec::new();
    for ((rays_name, rays), closest) in bunny_sets.into_iter().zip(&bunny_hits) {
        let slabs = |boxes: u32, mesh_bounds| slab_hits(rays, &data, triangles, boxes, mesh_bounds);
        let indexed = "triangle tests, indexed (descriptor)";
        let mut steps = vec![
            step("empty", "bench_empty"),
            step("ray load/store", "bench_rays"),
            step("slab test, mesh bounds", "bench_slabs_bounds")
                .checked(Reference::Cpu(slabs(1, true))),
            step("slab test (1 box)", "bench_slabs_one").checked(Reference::Cpu(slabs(1, false))),
            step(
                &format!("slab tests ({} boxes)", gpu::BENCH_BOXES),
                "bench_slabs",
            )
            .checked(Reference::Cpu(slabs(gpu::BENCH_BOXES, false))),
            step("geometry loads (descriptor)", "bench_geometry_loads"),
            step("geometry loads (address)", "bench_geometry_loads").addressed(),
            step("geometry loads (texel)", "bench_geometry_loads").texel(),
            step(indexed, "bench_triangles").reading_hits(),
            step("triangle tests, indexed (address)", "bench_triangles")
                .addressed()
                .reading_hits()
                .checked(same_as(indexed, true)),
            step("triangle tests, indexed (texel)", "bench_triangles")
                .texel()
                .reading_hits()
                .checked(same_as(indexed, true)),
            step(
                "triangle tests, vertex triplets",
                "bench_triangles_triplets",
            )
            .reading_hits()
            .checked(same_as(indexed, true)),
            step("triangle tests, Woop", "bench_triangles_woop")
                .reading_hits()
                .checked(same_as(indexed, false)),
        ];
        steps.extend(atomics_steps(float_film));
        steps.extend([
            step("grid walk (descriptor)", "bench_grid_walk"),
            step("grid walk, DDA only (descriptor)", "bench_grid_walk_dda"),
            step("grid walk (address)", "bench_grid_walk").addressed(),
            step("grid walk (texel)", "bench_grid_walk").texel(),
            step("closest_hit (descriptor)", "closest_hit"),
            step("closest_hit (address)", "closest_hit").addressed(),
            step("closest_hit (texel)", "closest_hit").texel(),
        ]);
        for s in steps {
            plans.push(Plan {
                probe: Probe {
                    arrays: s.arrays,
                    ..Default::default()
                },
                name: s.name,
                kernel_name: s.kernel.to_string(),
                renderer: &geometry,
                rays_name,
                rays,
                hits: s.reads_hits.then_some(closest.as_slice()),
                parameter: triangles,
                reference: s.reference,
            });
        }
    }
    let per_workgroup = Probe {
        workgroup_tallies: true,
        ..Default::default()
    };
    let fixed = &shade_renderers[0];
    let plain = Probe::default();
    let hits = Some(camera_hits.as_slice());
    let shade_rungs = [
        ("closest_hit", "closest_hit", plain, camera.as_slice(), None),
        ("shade", "shade", plain, &camera, hits),
        (
            "shade, every ray a miss",
            "shade",
            plain,
            &camera,
            Some(&all_misses),
        ),
        (
            "shade, rays sorted by object",
            "shade",
            plain,
            &sorted_camera,
            Some(&sorted_hits),
        ),
        (
            "shade, workgroup atomics",
            "shade",
            per_workgroup,
            &camera,
            hits,
        ),
        (
            "shade without statistics",
            "shade_no_stats",
            plain,
            &camera,
            hits,
        ),
        (
            "shade without film adds",
            "shade_no_film",
            plain,
            &camera,
            hits,
        ),
        (
            "shade without queue atomics",
            "shade_no_queue_atomics",
            plain,
            &camera,
            hits,
        ),
        (
            "shade without atomics",
            "shade_no_atomics",
            plain,
            &camera,
            hits,
        ),
        (
            "shade without the light loop",
            "shade_no_lights",
            plain,
            &camera,
            hits,
        ),
        (
            "shade without secondary rays",
            "shade_no_spawns",
            plain,
            &camera,
            hits,
        ),
    ];
    for (name, kernel, probe, rays, hits) in shade_rungs {
        plans.push(whitted_plan(fixed, name, kernel, probe, rays, hits));
    }
    if let Some(float) = shade_renderers.get(1) {
        plans.push(whitted_plan(
            float,
            "shade (float film)",
            "shade_float_film",
            plain,
            &camera,
            hits,
        ));
    }
    for s in atomics_steps(float_film) {
        plans.push(whitted_plan(fixed, &s.name, s.kernel, plain, &camera, None));
    }
    let plans = chosen(plans, &options.rungs)?;
    let kernels = plans
        .iter()
        .map(|p| p.renderer.probe_kernel(&p.kernel_name, p.probe))
        .collect::<Result<Vec<ProbeKernel>>>()?;

    // Warm-up: the first dispatch of a kernel compiles it; its records are what the checks read.
    let referenced: Vec<bool> = plans
        .iter()
        .map(|p| {
            p.reference.is_some() || plans.iter().any(|q| {
                q.rays_name == p.rays_name
                    && matches!(&q.reference, Some(Reference::Rung { name, .. }) if *name == p.name)
            })
        })
        .collect();
    let mut records = Vec::with_capacity(plans.len());
    for ((p, kernel), &keep) in plans.iter().zip(&kernels).zip(&referenced) {
        let hits = p.renderer.probe_hits(kernel, p.rays, p.hits, p.parameter)?;
        records.push(if keep { hits } else { Vec::new() });
    }
    let checks: Vec<Option<Check>> = plans
        .iter()
        .zip(&records)
        .map(|(p, got)| match &p.reference {
            None => None,
            Some(Reference::Cpu(want)) => Some(Check {
                against: CPU.to_string(),
                mismatches: exact_mismatches(got, want),
            }),
            Some(Reference::Rung { name, exact }) => plans
                .iter()
                .position(|q| q.rays_name == p.rays_name && q.name == *name)
                .map(|k| Check {
                    against: if *exact {
                        name.clone()
                    } else {
                        format!(
                            "{name}, to {WOOP_T_TOLERANCE:e} in t, {WOOP_UV_TOLERANCE:e} in u, v"
                        )
                    },
                    mismatches: if *exact {
                        exact_mismatches(got, &records[k])
                    } else {
                        woop_mismatches(got, &records[k])
                    },
                }),
        })
        .collect();
    drop(records);

    let time = |p: &Plan, kernel: &ProbeKernel| -> Result<f64> {
        p.renderer
            .time_kernel(kernel, p.rays, p.hits, p.parameter)?
            .ok_or_else(|| Error::Unsupported {
                device: context.info.name.clone(),
                msg: "no timestamp queries on the compute queue; suite kernels needs them".into(),
            })
    };
    let mut samples = vec![Vec::with_capacity(options.repeat); plans.len()];
    for _ in 0..options.repeat {
        for ((p, kernel), s) in plans.iter().zip(&kernels).zip(&mut samples) {
            s.push(time(p, kernel)?);
        }
    }
    let rungs = plans
        .iter()
        .zip(&samples)
        .zip(checks)
        .map(|((p, s), check)| Rung {
            name: p.name.clone(),
            kernel: p.kernel_name.clone(),
            rays_name: p.rays_name.to_string(),
            rays: p.rays.len(),
            gpu_seconds: Summary::of(s),
            samples: s.clone(),
            check,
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

/// The rays of the shade rungs.
const WHITTED_RAYS: &str = "whitted_1080p camera";

/// A rung on the shade rungs' rays.
fn whitted_plan<'a>(
    renderer: &'a Renderer,
    name: &str,
    kernel: &str,
    probe: Probe,
    rays: &'a [RayItem],
    hits: Option<&'a [HitItem]>,
) -> Plan<'a> {
    Plan {
        name: name.to_string(),
        renderer,
        probe,
        kernel_name: kernel.to_string(),
        rays_name: WHITTED_RAYS,
        rays,
        hits,
        parameter: 0,
        reference: None,
    }
}

/// The plans `patterns` name (each a rung's name, or `<rays>: <name>`); all of them when there
/// are no patterns. A pattern that names no rung is an invalid argument.
fn chosen<'a>(plans: Vec<Plan<'a>>, patterns: &[String]) -> Result<Vec<Plan<'a>>> {
    if patterns.is_empty() {
        return Ok(plans);
    }
    let matches = |p: &Plan, pattern: &str| {
        p.name == pattern || format!("{}: {}", p.rays_name, p.name) == pattern
    };
    if let Some(unknown) = patterns
        .iter()
        .find(|pattern| !plans.iter().any(|p| matches(p, pattern)))
    {
        let mut names: Vec<&str> = plans.iter().map(|p| p.name.as_str()).collect();
        names.dedup();
        return Err(Error::InvalidArgument {
            what: "bench rung",
            msg: format!("{unknown:?} names no rung; rungs: {}", names.join(", ")),
        });
    }
    Ok(plans
        .into_iter()
        .filter(|p| patterns.iter().any(|pattern| matches(p, pattern)))
        .collect())
}
