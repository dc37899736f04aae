//! The JSON profile of a render: device, scene and settings, then per frame the totals, the
//! bounces, the waves and every dispatch with its GPU time and queue traffic. The format is
//! documented field by field in docs/profile-format.md; keep the two in step.

use std::path::Path;

use std::collections::BTreeMap;

use super::{schema, HostSpan};
use crate::accel::GridStats;
use crate::error::Result;
use crate::gpu::BounceStats;
use crate::render::geometry::AccelStats;
use crate::render::{FrameStats, Renderer};
use crate::scene::Scene;
use crate::vk::{version_string, DeviceInfo};

/// What the scene holds, as the profile reports it.
#[derive(Clone, Debug, Default)]
pub struct SceneSummary {
    pub path: String,
    pub width: u32,
    pub height: u32,
    pub max_depth: u32,
    pub min_contribution: f32,
    pub objects: schema::Objects,
    pub lights: usize,
}

impl SceneSummary {
    pub fn new(scene: &Scene, path: &Path) -> SceneSummary {
        SceneSummary {
            path: path.display().to_string(),
            width: scene.camera.width,
            height: scene.camera.height,
            max_depth: scene.render.max_depth,
            min_contribution: scene.render.min_contribution,
            objects: schema::Objects::of(scene),
            lights: scene.lights.len(),
        }
    }
}

/// A profile being assembled: one per `luch render --profile`. [`Profile::schema`] is what it
/// writes.
pub struct Profile {
    devices: Vec<schema::Device>,
    scene: schema::Scene,
    settings: schema::Settings,
    device_names: Vec<String>,
    host: Vec<HostSpan>,
    frames: Vec<FrameStats>,
}

fn ms(ns: f64) -> f64 {
    ns * 1e-6
}

fn span(span: &HostSpan) -> schema::Span {
    schema::Span {
        name: span.name.clone(),
        device: span.device,
        start_ms: ms(span.start_ns),
        duration_ms: ms(span.duration_ns),
    }
}

fn counters(b: &BounceStats) -> schema::Counters {
    schema::Counters {
        rays: b.rays.into(),
        hits: b.hits.into(),
        misses: b.misses.into(),
        spawned: b.spawned.into(),
        cut_depth: b.cut_depth.into(),
        cut_contribution: b.cut_contribution.into(),
        dropped: b.dropped.into(),
        shadow_rays: b.shadow_rays.into(),
        shadow_unoccluded: b.shadow_unoccluded.into(),
        shadow_dropped: b.shadow_dropped.into(),
    }
}

/// Million items per second; `None` without a time.
fn rate(items: u64, ns: Option<f64>) -> Option<f64> {
    ns.filter(|&ns| ns > 0.0).map(|ns| items as f64 / ns * 1e3)
}

fn accel(stats: &AccelStats) -> schema::Accel {
    schema::Accel {
        kind: stats.kind.name().to_string(),
        primitives: stats.primitives,
        nodes: stats.nodes,
        references: stats.references,
        depth: stats.depth,
        bytes: stats.bytes,
        bytes_per_primitive: stats.bytes_per_primitive(),
        build_ms: stats.build_seconds * 1e3,
    }
}

fn grid(stats: &GridStats, resolution: [u32; 3]) -> schema::Grid {
    schema::Grid {
        resolution,
        cells: resolution.iter().map(|&n| u64::from(n)).product(),
        empty_cells: stats.empty_cells,
        primitives: stats.primitives,
        references: stats.references,
        bytes: stats.bytes,
        build_ms: stats.build_seconds * 1e3,
    }
}

impl schema::Device {
    /// The profile's description of `info`.
    pub fn new(info: &DeviceInfo) -> schema::Device {
        schema::Device {
            name: info.name.clone(),
            device_type: info.device_type.into(),
            driver: info.driver.clone(),
            api_version: version_string(info.api_version),
            subgroup_size: info.subgroup_size,
            timestamp_period_ns: info.timestamp_period_ns.map(f64::from),
            timestamp_valid_bits: info.timestamp_valid_bits,
            float_atomics: info.float_atomics,
            limits: schema::Limits {
                max_storage_buffer_range: info.max_storage_buffer_range,
                max_uniform_buffer_range: info.max_uniform_buffer_range,
                max_texel_buffer_elements: info.max_texel_buffer_elements,
                max_push_constants_size: info.max_push_constants_size,
                max_compute_workgroup_count: info.max_compute_workgroup_count,
                max_compute_workgroup_size: info.max_compute_workgroup_size,
                max_compute_workgroup_invocations: info.max_compute_workgroup_invocations,
            },
        }
    }
}

impl Profile {
    /// Starts a profile of `renderer` rendering the scene `scene`.
    pub fn new(info: &DeviceInfo, scene: &SceneSummary, renderer: &Renderer) -> Profile {
        Profile::shared(std::slice::from_ref(info), scene, renderer)
    }

    /// Starts a profile of renderers on `devices` sharing each frame
    /// ([`crate::render::render_shared`]), `renderer` the first of them; the setup spans of the
    /// others are added with [`Profile::add_host_span`].
    pub fn shared(devices: &[DeviceInfo], scene: &SceneSummary, renderer: &Renderer) -> Profile {
        let g = renderer.geometry_stats();
        let options = renderer.options();
        let sizes = renderer.queue_sizes();
        let scene = schema::Scene {
            path: scene.path.clone(),
            width: scene.width,
            height: scene.height,
            max_depth: scene.max_depth,
            min_contribution: scene.min_contribution.into(),
            objects: scene.objects.clone(),
            lights: scene.lights,
            mesh_triangles: g.triangles,
            accel: g.accels.to_string(),
            top_accel: accel(&g.top_accel),
            mesh_accels: g.mesh_accels.iter().map(accel).collect(),
            top_grid: grid(&g.top_grid, g.top_resolution),
            mesh_grids: g
                .mesh_grids
                .iter()
                .zip(&g.mesh_resolutions)
                .map(|(s, &r)| grid(s, r))
                .collect(),
            geometry_bytes: renderer.geometry_bytes(),
            buffers: renderer
                .buffer_bytes()
                .into_iter()
                .map(|(name, bytes)| schema::Buffer { name, bytes })
                .collect(),
        };
        let settings = schema::Settings {
            film: options.film,
            grid_density: options
                .grid_density
                .unwrap_or(crate::accel::DEFAULT_DENSITY)
                .into(),
            accel: g.accels.to_string(),
            workgroup_size: renderer.workgroup_size(),
            wave_size: sizes.wave_size,
            ray_capacity: sizes.ray_capacity,
            shadow_capacity: sizes.shadow_capacity,
            aov: options.aov,
            geometry_access: options.geometry_access,
            atomics: options.atomics,
            addressed_arrays: crate::render::array_names(renderer.addressed_arrays())
                .into_iter()
                .map(String::from)
                .collect(),
            texel_arrays: crate::render::array_names(renderer.texel_arrays())
                .into_iter()
                .map(String::from)
                .collect(),
        };
        Profile {
            devices: devices.iter().map(schema::Device::new).collect(),
            scene,
            settings,
            device_names: devices.iter().map(|d| d.name.clone()).collect(),
            host: renderer.setup_spans().to_vec(),
            frames: Vec::new(),
        }
    }

    /// Adds host-side work done outside the renderer (scene load, writing files).
    pub fn add_host_span(&mut self, span: HostSpan) {
        self.host.push(span);
        self.host.sort_by(|a, b| a.start_ns.total_cmp(&b.start_ns));
    }

    /// Adds a rendered frame.
    pub fn add_frame(&mut self, stats: &FrameStats) {
        self.frames.push(stats.clone());
    }

    fn frame(index: usize, stats: &FrameStats) -> schema::Frame {
        let gpu_ns = stats.gpu_seconds().map(|s| s * 1e9);
        let mut stages = BTreeMap::new();
        for d in &stats.dispatch_log {
            stages
                .entry(d.stage)
                .or_insert_with(|| schema::StageTotal {
                    dispatches: 0,
                    gpu_ms: stats.stage_ns.get(&d.stage).map(|&ns| ms(ns)),
                })
                .dispatches += 1;
        }
        let bounces = stats
            .bounces
            .iter()
            .enumerate()
            .map(|(d, b)| schema::FrameBounce {
                counters: counters(b),
                bounce: d,
                gpu_ms: gpu_ns.and(stats.bounce_ns.get(d)).map(|&ns| ms(ns)),
            })
            .collect();
        let wave_log = stats
            .wave_log
            .iter()
            .map(|w| {
                let gpu: f64 = stats
                    .dispatch_log
                    .iter()
                    .filter(|d| d.device == w.device && d.wave == w.index && d.batch == w.batch)
                    .filter_map(|d| d.gpu_ns)
                    .sum();
                schema::Wave {
                    device: w.device,
                    index: w.index,
                    batch: w.batch,
                    first_pixel: w.first_pixel,
                    pixels: w.pixel_count,
                    retraced: w.retraced,
                    gpu_ms: gpu_ns.map(|_| ms(gpu)),
                    bounces: w.bounces.iter().map(counters).collect(),
                }
            })
            .collect();
        let dispatches = stats
            .dispatch_log
            .iter()
            .map(|d| schema::Dispatch {
                device: d.device,
                stage: d.stage,
                wave: d.wave,
                bounce: d.bounce,
                batch: d.batch,
                gpu_start_ms: d.gpu_start_ns.map(ms),
                gpu_ms: d.gpu_ns.map(ms),
                items_in: d.items_in,
                items_out: d.items_out,
                mitems_per_s: rate(d.items_in, d.gpu_ns),
            })
            .collect();
        schema::Frame {
            index,
            wall_ms: stats.wall_seconds * 1e3,
            gpu_ms: gpu_ns.map(ms),
            gpu_anchor_ms: stats.gpu_anchor_ns.map(ms),
            gpu_clock: if stats.gpu_clock_calibrated {
                schema::GpuClock::Calibrated
            } else {
                schema::GpuClock::FirstSubmission
            },
            rays: stats.rays(),
            shadow_rays: stats.shadow_rays(),
            dropped: stats.dropped(),
            mrays_per_s: stats.mrays_per_second(),
            waves: stats.waves,
            retraced_waves: stats.retried_waves,
            dispatch_count: stats.dispatch_log.len(),
            stages,
            costs: stats.costs.map(|c| {
                let per = |n: u64| n as f64 / (c.rays + c.shadow_rays).max(1) as f64;
                let by_kind: Vec<(String, u64)> = crate::shape::Kind::ALL
                    .into_iter()
                    .map(|k| (k.name().to_owned(), c.kind_tests[k.code() as usize]))
                    .filter(|&(_, n)| n > 0)
                    .collect();
                schema::Costs {
                    cells: c.cells,
                    tests: c.tests,
                    intervals: c.intervals,
                    cells_per_ray: per(c.cells),
                    tests_per_ray: per(c.tests),
                    intervals_per_ray: per(c.intervals),
                    tests_per_ray_by_kind: by_kind
                        .iter()
                        .map(|(k, n)| (k.clone(), per(*n)))
                        .collect(),
                    tests_by_kind: by_kind.into_iter().collect(),
                }
            }),
            bounces,
            wave_log,
            dispatches,
            host: stats.host_spans.iter().map(span).collect(),
        }
    }

    /// The whole profile, as it is written.
    pub fn schema(&self) -> schema::Profile {
        schema::Profile {
            format: schema::PROFILE_FORMAT.to_string(),
            version: schema::PROFILE_VERSION,
            luch_version: env!("CARGO_PKG_VERSION").to_string(),
            device: self.devices.first().cloned().unwrap_or_default(),
            devices: self.devices.clone(),
            scene: self.scene.clone(),
            settings: self.settings.clone(),
            host: self.host.iter().map(span).collect(),
            frames: self
                .frames
                .iter()
                .enumerate()
                .map(|(i, f)| Self::frame(i, f))
                .collect(),
        }
    }

    /// The frames added so far.
    pub fn frames(&self) -> &[FrameStats] {
        &self.frames
    }

    /// The profiled devices' names, in order.
    pub fn device_names(&self) -> &[String] {
        &self.device_names
    }

    /// Host spans outside the frames.
    pub fn host_spans(&self) -> &[HostSpan] {
        &self.host
    }

    /// Writes the profile as pretty-printed JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        super::write_json(path, &self.schema())
    }

    /// Writes the timeline as Chrome trace-event JSON, atomically.
    pub fn write_trace_events(&self, path: &Path) -> Result<()> {
        super::write_json(path, &super::trace_events(self))
    }
}
