//! The JSON profile of a render: device, scene and settings, then per frame the totals, the
//! bounces, the waves and every dispatch with its GPU time and queue traffic. The format is
//! documented field by field in docs/profile-format.md; keep the two in step.

use std::path::Path;

use serde_json::{json, Value};

use super::HostSpan;
use crate::error::Result;
use crate::gpu::BounceStats;
use crate::render::{FrameStats, Renderer};
use crate::scene::{Scene, Shape};
use crate::vk::{version_string, DeviceInfo};

/// Identifies the format; bumped when a field changes meaning or goes away.
pub const PROFILE_VERSION: u32 = 1;

/// What the scene holds, as the profile reports it.
#[derive(Clone, Debug, Default)]
pub struct SceneSummary {
    pub path: String,
    pub width: u32,
    pub height: u32,
    pub max_depth: u32,
    pub min_contribution: f32,
    pub spheres: usize,
    pub planes: usize,
    pub triangles: usize,
    pub mesh_instances: usize,
    pub lights: usize,
}

impl SceneSummary {
    pub fn new(scene: &Scene, path: &Path) -> SceneSummary {
        let mut s = SceneSummary {
            path: path.display().to_string(),
            width: scene.camera.width,
            height: scene.camera.height,
            max_depth: scene.render.max_depth,
            min_contribution: scene.render.min_contribution,
            lights: scene.lights.len(),
            ..Default::default()
        };
        for object in &scene.objects {
            match object.shape {
                Shape::Sphere { .. } => s.spheres += 1,
                Shape::Plane { .. } => s.planes += 1,
                Shape::Triangle { .. } => s.triangles += 1,
                Shape::Mesh { .. } => s.mesh_instances += 1,
                Shape::Box(_)
                | Shape::Disk(_)
                | Shape::Cylinder(_)
                | Shape::Cone(_)
                | Shape::Torus(_)
                | Shape::Quadric(_) => {}
            }
        }
        s
    }
}

/// A profile being assembled: one per `luch render --profile`.
pub struct Profile {
    header: Value,
    device_name: String,
    host: Vec<HostSpan>,
    frames: Vec<FrameStats>,
}

fn ms(ns: f64) -> f64 {
    ns * 1e-6
}

fn host_span(span: &HostSpan) -> Value {
    json!({
        "name": span.name,
        "start_ms": ms(span.start_ns),
        "duration_ms": ms(span.duration_ns),
    })
}

fn bounce_counts(b: &BounceStats) -> Value {
    json!({
        "rays": b.rays,
        "hits": b.hits,
        "misses": b.misses,
        "spawned": b.spawned,
        "cut_depth": b.cut_depth,
        "cut_contribution": b.cut_contribution,
        "dropped": b.dropped,
        "shadow_rays": b.shadow_rays,
        "shadow_unoccluded": b.shadow_unoccluded,
        "shadow_dropped": b.shadow_dropped,
    })
}

/// Million items per second; `None` without a time.
fn rate(items: u64, ns: Option<f64>) -> Value {
    match ns {
        Some(ns) if ns > 0.0 => json!(items as f64 / ns * 1e3),
        _ => Value::Null,
    }
}

pub fn device_json(info: &DeviceInfo) -> Value {
    json!({
        "name": info.name,
        "type": info.type_name(),
        "driver": info.driver,
        "api_version": version_string(info.api_version),
        "subgroup_size": info.subgroup_size,
        "timestamp_period_ns": info.timestamp_period_ns,
        "timestamp_valid_bits": info.timestamp_valid_bits,
        "float_atomics": info.float_atomics,
        "limits": {
            "max_storage_buffer_range": info.max_storage_buffer_range,
            "max_uniform_buffer_range": info.max_uniform_buffer_range,
            "max_push_constants_size": info.max_push_constants_size,
            "max_compute_workgroup_count": info.max_compute_workgroup_count,
            "max_compute_workgroup_size": info.max_compute_workgroup_size,
            "max_compute_workgroup_invocations": info.max_compute_workgroup_invocations,
        },
    })
}

impl Profile {
    /// Starts a profile of `renderer` rendering the scene `scene`.
    pub fn new(info: &DeviceInfo, scene: &SceneSummary, renderer: &Renderer) -> Profile {
        let g = renderer.geometry_stats();
        let options = renderer.options();
        let sizes = renderer.queue_sizes();
        let grid = |stats: &crate::accel::GridStats, resolution: [u32; 3]| {
            json!({
                "resolution": resolution,
                "cells": resolution.iter().map(|&n| n as u64).product::<u64>(),
                "empty_cells": stats.empty_cells,
                "primitives": stats.primitives,
                "references": stats.references,
                "bytes": stats.bytes,
                "build_ms": stats.build_seconds * 1e3,
            })
        };
        let buffers: Vec<Value> = renderer
            .buffer_bytes()
            .into_iter()
            .map(|(name, bytes)| json!({ "name": name, "bytes": bytes }))
            .collect();
        let header = json!({
            "format": "luch-profile",
            "version": PROFILE_VERSION,
            "luch_version": env!("CARGO_PKG_VERSION"),
            "device": device_json(info),
            "scene": {
                "path": scene.path,
                "width": scene.width,
                "height": scene.height,
                "max_depth": scene.max_depth,
                "min_contribution": scene.min_contribution,
                "objects": {
                    "spheres": scene.spheres,
                    "planes": scene.planes,
                    "triangles": scene.triangles,
                    "mesh_instances": scene.mesh_instances,
                },
                "lights": scene.lights,
                "mesh_triangles": g.triangles,
                "top_grid": grid(&g.top_grid, g.top_resolution),
                "mesh_grids": g.mesh_grids.iter().zip(&g.mesh_resolutions)
                    .map(|(s, &r)| grid(s, r)).collect::<Vec<_>>(),
                "geometry_bytes": renderer.geometry_bytes(),
                "buffers": buffers,
            },
            "settings": {
                "film": format!("{:?}", options.film),
                "grid_density": options.grid_density.unwrap_or(crate::accel::DEFAULT_DENSITY),
                "workgroup_size": renderer.workgroup_size(),
                "wave_size": sizes.wave_size,
                "ray_capacity": sizes.ray_capacity,
                "shadow_capacity": sizes.shadow_capacity,
                "aov": options.aov,
                "geometry_access": options.geometry_access.name(),
                "atomics": options.atomics.name(),
                "addressed_arrays":
                    crate::render::geometry_array_names(renderer.addressed_arrays()),
            },
        });
        Profile {
            header,
            device_name: info.name.clone(),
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

    fn frame_json(index: usize, stats: &FrameStats) -> Value {
        let gpu_ns = stats.gpu_seconds().map(|s| s * 1e9);
        let stages: serde_json::Map<String, Value> = crate::render::Stage::ALL
            .iter()
            .filter_map(|stage| {
                let dispatches = stats
                    .dispatch_log
                    .iter()
                    .filter(|d| d.stage == *stage)
                    .count();
                let gpu = stats.stage_ns.get(stage).map(|&ns| ms(ns));
                (dispatches > 0).then(|| {
                    (
                        stage.name().to_string(),
                        json!({ "dispatches": dispatches, "gpu_ms": gpu }),
                    )
                })
            })
            .collect();
        let bounces: Vec<Value> = stats
            .bounces
            .iter()
            .enumerate()
            .map(|(d, b)| {
                let mut v = bounce_counts(b);
                v["bounce"] = json!(d);
                v["gpu_ms"] = match (gpu_ns, stats.bounce_ns.get(d)) {
                    (Some(_), Some(&ns)) => json!(ms(ns)),
                    _ => Value::Null,
                };
                v
            })
            .collect();
        let waves: Vec<Value> = stats
            .wave_log
            .iter()
            .map(|w| {
                let gpu: f64 = stats
                    .dispatch_log
                    .iter()
                    .filter(|d| d.wave == w.index && d.batch == w.batch)
                    .filter_map(|d| d.gpu_ns)
                    .sum();
                json!({
                    "index": w.index,
                    "batch": w.batch,
                    "first_pixel": w.first_pixel,
                    "pixels": w.pixel_count,
                    "retraced": w.retraced,
                    "gpu_ms": gpu_ns.map(|_| ms(gpu)),
                    "bounces": w.bounces.iter().map(bounce_counts).collect::<Vec<_>>(),
                })
            })
            .collect();
        let dispatches: Vec<Value> = stats
            .dispatch_log
            .iter()
            .map(|d| {
                json!({
                    "stage": d.stage.name(),
                    "wave": d.wave,
                    "bounce": d.bounce,
                    "batch": d.batch,
                    "gpu_start_ms": d.gpu_start_ns.map(ms),
                    "gpu_ms": d.gpu_ns.map(ms),
                    "items_in": d.items_in,
                    "items_out": d.items_out,
                    "mitems_per_s": rate(d.items_in, d.gpu_ns),
                })
            })
            .collect();
        json!({
            "index": index,
            "wall_ms": stats.wall_seconds * 1e3,
            "gpu_ms": gpu_ns.map(ms),
            "gpu_anchor_ms": stats.gpu_anchor_ns.map(ms),
            "gpu_clock": if stats.gpu_clock_calibrated { "calibrated" } else { "first submission" },
            "rays": stats.rays(),
            "shadow_rays": stats.shadow_rays(),
            "dropped": stats.dropped(),
            "mrays_per_s": stats.mrays_per_second(),
            "waves": stats.waves,
            "retraced_waves": stats.retried_waves,
            "dispatch_count": stats.dispatch_log.len(),
            "stages": stages,
            "costs": stats.costs.map(|c| {
                let per = |n: u64, d: u64| n as f64 / d.max(1) as f64;
                json!({
                    "cells": c.cells,
                    "tests": c.tests,
                    "cells_per_ray": per(c.cells, c.rays + c.shadow_rays),
                    "tests_per_ray": per(c.tests, c.rays + c.shadow_rays),
                })
            }),
            "bounces": bounces,
            "wave_log": waves,
            "dispatches": dispatches,
            "host": stats.host_spans.iter().map(host_span).collect::<Vec<_>>(),
        })
    }

    /// The whole profile as a JSON value.
    pub fn to_json(&self) -> Value {
        let mut v = self.header.clone();
        v["host"] = Value::Array(self.host.iter().map(host_span).collect());
        v["frames"] = self
            .frames
            .iter()
            .enumerate()
            .map(|(i, f)| Self::frame_json(i, f))
            .collect();
        v
    }

    /// The frames added so far.
    pub fn frames(&self) -> &[FrameStats] {
        &self.frames
    }

    /// The profiled device's name.
    pub fn device_name(&self) -> &str {
        &self.device_name
    }

    /// Host spans outside the frames.
    pub fn host_spans(&self) -> &[HostSpan] {
        &self.host
    }

    /// Writes the profile as pretty-printed JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        super::write_json(path, &self.to_json())
    }

    /// Writes the timeline as Chrome trace-event JSON, atomically.
    pub fn write_trace_events(&self, path: &Path) -> Result<()> {
        super::write_json(path, &super::trace_events(self))
    }
}
