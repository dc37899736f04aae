//! Suite `render`: whole frames of the scenes under `scenes/bench/` (Whitted at 1080p, a
//! thousand spheres, the bunny's primary rays, the bunny in mirror and glass, ten thousand
//! objects of every kind, a thousand CSGs, a closed room of boxes as boxes and as triangles),
//! per setting of a sweep over grid density, workgroup size, wave size, geometry access,
//! atomics, sampling and acceleration structure.
//!
//! For each scene, one renderer per setting is built and warmed up (Mesa compiles each kernel
//! on its first dispatch); then the settings are rendered round-robin, `repeat` times each, so
//! that drift in the machine's speed falls on all of them alike. Times are GPU times from
//! timestamp queries (per stage and in total) and host wall-clock times of the whole render;
//! rates are rays (camera, secondary and shadow) per second of GPU time.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::report::{markdown_table, validation_note, Summary};
use super::schema;
use super::BenchOptions;
use crate::accel::AccelChoice;
use crate::render::{Atomics, FrameStats, GeometryAccess, RenderOptions, Renderer};
use crate::sampling::Sampler;
use crate::scene::Scene;
use crate::vk::{Context, ContextDesc};
use crate::{Error, Result};

/// Sweep keys of the render suite.
pub const SWEEP_WORKGROUP_SIZE: &str = "workgroup-size";
pub const SWEEP_WAVE_SIZE: &str = "wave-size";
pub const SWEEP_GEOMETRY_ACCESS: &str = "geometry-access";
pub const SWEEP_ATOMICS: &str = "atomics";
/// N of N×N samples per pixel (a pass each), overriding the scene's `[render] samples`.
pub const SWEEP_SAMPLES: &str = "samples";
/// The sampler, overriding the scene's `[render] sampler`.
pub const SWEEP_SAMPLER: &str = "sampler";
/// The acceleration structures (`--accel`'s values, with `+` for the comma of a mixed one:
/// `top:bvh+mesh:grid`), overriding the scene's `[render] accel`.
pub const SWEEP_ACCEL: &str = "accel";

/// One combination of swept values; `None` is the renderer's default.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Setting {
    pub grid_density: Option<f32>,
    pub workgroup_size: Option<u32>,
    pub wave_size: Option<u32>,
    pub geometry_access: Option<GeometryAccess>,
    pub atomics: Option<Atomics>,
    pub samples: Option<u32>,
    pub sampler: Option<Sampler>,
    pub accel: Option<AccelChoice>,
}

impl Setting {
    /// `key=value` of every swept key, or "default".
    pub fn label(&self) -> String {
        let mut parts = Vec::new();
        if let Some(v) = self.grid_density {
            parts.push(format!("{}={v}", super::SWEEP_GRID_DENSITY));
        }
        if let Some(v) = self.workgroup_size {
            parts.push(format!("{SWEEP_WORKGROUP_SIZE}={v}"));
        }
        if let Some(v) = self.wave_size {
            parts.push(format!("{SWEEP_WAVE_SIZE}={v}"));
        }
        if let Some(v) = self.geometry_access {
            parts.push(format!("{SWEEP_GEOMETRY_ACCESS}={}", v.name()));
        }
        if let Some(v) = self.atomics {
            parts.push(format!("{SWEEP_ATOMICS}={}", v.name()));
        }
        if let Some(v) = self.samples {
            parts.push(format!("{SWEEP_SAMPLES}={v}"));
        }
        if let Some(v) = self.sampler {
            parts.push(format!("{SWEEP_SAMPLER}={}", v.name()));
        }
        if let Some(v) = self.accel {
            parts.push(format!("{SWEEP_ACCEL}={v}"));
        }
        if parts.is_empty() {
            "default".into()
        } else {
            parts.join(" ")
        }
    }

    fn options(&self) -> RenderOptions {
        RenderOptions {
            grid_density: self.grid_density,
            accel: self.accel,
            workgroup_size: self.workgroup_size,
            wave_size: self.wave_size,
            geometry_access: self.geometry_access.unwrap_or_default(),
            atomics: self.atomics.unwrap_or_default(),
            ..Default::default()
        }
    }

    /// `scene` with this setting's sampling.
    fn scene(&self, scene: &Scene) -> Scene {
        let mut scene = scene.clone();
        let sampling = &mut scene.render.sampling;
        sampling.samples = self.samples.unwrap_or(sampling.samples);
        sampling.sampler = self.sampler.unwrap_or(sampling.sampler);
        scene
    }
}

/// Every combination of the sweep's values (the cartesian product, first key slowest).
pub fn settings(sweep: &[(String, Vec<String>)]) -> Result<Vec<Setting>> {
    let invalid = |msg: String| Error::InvalidArgument {
        what: "bench sweep",
        msg,
    };
    let mut out = vec![Setting::default()];
    let mut seen = Vec::new();
    for (key, values) in sweep {
        if seen.contains(key) {
            return Err(invalid(format!("{key} given twice")));
        }
        seen.push(key.clone());
        if values.is_empty() || values.iter().any(|v| v.is_empty()) {
            return Err(invalid(format!("{key} has an empty value")));
        }
        let mut next = Vec::new();
        for setting in &out {
            for value in values {
                let mut s = *setting;
                let positive_int = || match value.parse::<u32>() {
                    Ok(v) if v > 0 => Ok(v),
                    _ => Err(invalid(format!(
                        "{key}={value}: must be a whole number of at least 1"
                    ))),
                };
                match key.as_str() {
                    super::SWEEP_GRID_DENSITY => match value.parse::<f32>() {
                        Ok(v) if v.is_finite() && v > 0.0 => s.grid_density = Some(v),
                        _ => {
                            return Err(invalid(format!(
                                "{key}={value}: must be a positive number"
                            )))
                        }
                    },
                    SWEEP_WORKGROUP_SIZE => s.workgroup_size = Some(positive_int()?),
                    SWEEP_WAVE_SIZE => s.wave_size = Some(positive_int()?),
                    SWEEP_SAMPLES => s.samples = Some(positive_int()?),
                    SWEEP_SAMPLER => match Sampler::ALL.into_iter().find(|k| k.name() == value) {
                        Some(k) => s.sampler = Some(k),
                        None => {
                            return Err(invalid(format!(
                                "{key}={value}: must be grid, jittered, adaptive or random"
                            )))
                        }
                    },
                    SWEEP_ATOMICS => match Atomics::parse(value) {
                        Some(a) => s.atomics = Some(a),
                        None => {
                            return Err(invalid(format!("{key}={value}: must be ray or workgroup")))
                        }
                    },
                    // Values are split at commas, so a mixed choice is written
                    // top:bvh+mesh:grid there.
                    SWEEP_ACCEL => match AccelChoice::parse(&value.replace('+', ",")) {
                        Ok(a) => s.accel = Some(a),
                        Err(msg) => return Err(invalid(format!("{key}={value}: {msg}"))),
                    },
                    SWEEP_GEOMETRY_ACCESS => match GeometryAccess::parse(value) {
                        Some(a) => s.geometry_access = Some(a),
                        None => {
                            return Err(invalid(format!(
                                "{key}={value}: must be auto, descriptor or address"
                            )))
                        }
                    },
                    _ => {
                        return Err(invalid(format!(
                            "unknown key {key:?}; known keys: {}, {SWEEP_WORKGROUP_SIZE}, \
                             {SWEEP_WAVE_SIZE}, {SWEEP_GEOMETRY_ACCESS}, {SWEEP_ATOMICS}, \
                             {SWEEP_SAMPLES}, {SWEEP_SAMPLER}, {SWEEP_ACCEL}",
                            super::SWEEP_GRID_DENSITY
                        )))
                    }
                }
                next.push(s);
            }
        }
        out = next;
    }
    Ok(out)
}

/// The scene files of the suite: every `.toml` in `dir`, by name.
pub fn scene_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::InvalidArgument {
        what: "bench scenes",
        msg: format!("{}: {e}", dir.display()),
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Error::InvalidArgument {
            what: "bench scenes",
            msg: format!("{}: no .toml scene files", dir.display()),
        });
    }
    Ok(files)
}

/// One scene at one setting, over the repetitions.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneRun {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub setting: Setting,
    /// Rays and shadow rays of one frame (the same every repetition).
    pub rays: u64,
    pub shadow_rays: u64,
    /// Seconds of GPU time per frame (all stages), when the device has timestamps.
    pub gpu_seconds: Option<Summary>,
    /// Host wall-clock seconds per frame.
    pub wall_seconds: Summary,
    /// GPU seconds per frame, per stage.
    pub stage_seconds: BTreeMap<&'static str, Summary>,
    /// Million rays of all kinds per second of GPU time (of wall time without timestamps).
    pub mrays_per_second: Summary,
}

/// What the render suite measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneReport {
    pub device: String,
    pub driver: String,
    pub repeat: usize,
    pub runs: Vec<SceneRun>,
    pub validation_messages: Vec<String>,
}

/// Runs the render suite.
pub fn run(options: &BenchOptions) -> Result<SceneReport> {
    if options.repeat == 0 {
        return Err(Error::InvalidArgument {
            what: "bench repeat",
            msg: "must be at least 1".into(),
        });
    }
    let settings = settings(&options.sweep)?;
    let files = scene_files(&options.scenes_dir)?;
    let scenes = files
        .iter()
        .map(|f| Scene::load(f).map(|s| (f, s)))
        .collect::<Result<Vec<_>>>()?;
    let context = Arc::new(Context::new(&ContextDesc {
        device: options.device.clone(),
        validation: options.validation,
    })?);
    let mut report = SceneReport {
        device: context.info.name.clone(),
        driver: context.info.driver.clone(),
        repeat: options.repeat,
        ..Default::default()
    };
    for (file, scene) in &scenes {
        let name = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let renderers = settings
            .iter()
            .map(|s| Renderer::new(&context, &s.scene(scene), s.options()))
            .collect::<Result<Vec<_>>>()?;
        for r in &renderers {
            r.render()?;
        }
        let mut frames: Vec<Vec<FrameStats>> = vec![Vec::new(); renderers.len()];
        for _ in 0..options.repeat {
            for (r, out) in renderers.iter().zip(&mut frames) {
                out.push(r.render()?.stats);
            }
        }
        for (setting, stats) in settings.iter().zip(&frames) {
            report.runs.push(summarise(&name, scene, *setting, stats));
        }
        log::info!("bench: {name} measured");
    }
    report.validation_messages = context.validation_messages();
    Ok(report)
}

fn summarise(name: &str, scene: &Scene, setting: Setting, frames: &[FrameStats]) -> SceneRun {
    let of =
        |f: &dyn Fn(&FrameStats) -> f64| Summary::of(&frames.iter().map(f).collect::<Vec<_>>());
    let mut stage_seconds = BTreeMap::new();
    if let Some(first) = frames.first() {
        for stage in first.stage_ns.keys() {
            stage_seconds.insert(
                stage.name(),
                of(&|f| f.stage_ns.get(stage).copied().unwrap_or(0.0) * 1e-9),
            );
        }
    }
    let timed = frames.iter().all(|f| f.gpu_seconds().is_some());
    SceneRun {
        scene: name.to_string(),
        width: scene.camera.width,
        height: scene.camera.height,
        setting,
        rays: frames.first().map_or(0, |f| f.rays()),
        shadow_rays: frames.first().map_or(0, |f| f.shadow_rays()),
        gpu_seconds: timed.then(|| of(&|f| f.gpu_seconds().unwrap_or(0.0))),
        wall_seconds: of(&|f| f.wall_seconds),
        stage_seconds,
        mrays_per_second: of(&|f| f.mrays_per_second()),
    }
}

fn ms(s: &Summary) -> String {
    format!(
        "{:.1} ({:.1}–{:.1})",
        s.median * 1e3,
        s.min * 1e3,
        s.max * 1e3
    )
}

impl SceneReport {
    /// Markdown tables: every scene and setting with its times per stage; then, for a sweep,
    /// the fastest setting per scene.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "luch bench --suite render | {} | {} | median (min–max) of {} frames after a warm-up\n",
            self.device, self.driver, self.repeat
        );
        let stages: Vec<&str> = {
            let mut s: Vec<&str> = self
                .runs
                .iter()
                .flat_map(|r| r.stage_seconds.keys().copied())
                .collect();
            s.sort_by_key(|name| stage_order(name));
            s.dedup();
            s
        };
        let mut headers = vec!["scene", "setting", "rays + shadow", "GPU ms", "wall ms"];
        let stage_headers: Vec<String> = stages.iter().map(|s| format!("{s} ms")).collect();
        headers.extend(stage_headers.iter().map(String::as_str));
        headers.push("Mrays/s");
        let rows: Vec<Vec<String>> = self
            .runs
            .iter()
            .map(|r| {
                let mut row = vec![
                    format!("{} {}x{}", r.scene, r.width, r.height),
                    r.setting.label(),
                    format!("{} + {}", r.rays, r.shadow_rays),
                    r.gpu_seconds.as_ref().map_or("–".into(), ms),
                    ms(&r.wall_seconds),
                ];
                for s in &stages {
                    row.push(
                        r.stage_seconds
                            .get(s)
                            .map_or("–".into(), |v| format!("{:.1}", v.median * 1e3)),
                    );
                }
                row.push(format!("{:.2}", r.mrays_per_second.median));
                row
            })
            .collect();
        out += &markdown_table(&headers, &rows);
        let swept = self.runs.iter().any(|r| r.setting != Setting::default());
        if swept {
            let _ = writeln!(out, "\nFastest setting per scene (median Mrays/s):\n");
            let mut best_rows = Vec::new();
            let mut names: Vec<&str> = self.runs.iter().map(|r| r.scene.as_str()).collect();
            names.dedup();
            for name in names {
                let runs: Vec<&SceneRun> = self.runs.iter().filter(|r| r.scene == name).collect();
                let Some(best) = runs.iter().max_by(|a, b| {
                    a.mrays_per_second
                        .median
                        .total_cmp(&b.mrays_per_second.median)
                }) else {
                    continue;
                };
                let slowest = runs
                    .iter()
                    .map(|r| r.mrays_per_second.median)
                    .fold(f64::INFINITY, f64::min);
                best_rows.push(vec![
                    name.to_string(),
                    best.setting.label(),
                    format!("{:.2}", best.mrays_per_second.median),
                    format!("{:.2}×", best.mrays_per_second.median / slowest.max(1e-12)),
                ]);
            }
            out += &markdown_table(
                &["scene", "fastest setting", "Mrays/s", "vs slowest"],
                &best_rows,
            );
        }
        out += &validation_note(&self.validation_messages);
        out
    }

    /// The report as it is written as JSON (times in seconds, rates in million rays per
    /// second).
    pub fn schema(&self) -> schema::RenderSuite {
        schema::RenderSuite {
            version: schema::BENCH_VERSION,
            device: self.device.clone(),
            driver: self.driver.clone(),
            repeat: self.repeat,
            timing: "GPU seconds from timestamp queries; wall-clock seconds of Renderer::render"
                .to_string(),
            runs: self
                .runs
                .iter()
                .map(|r| schema::RenderRun {
                    scene: r.scene.clone(),
                    width: r.width,
                    height: r.height,
                    setting: schema::RunSetting {
                        grid_density: r.setting.grid_density.map(f64::from),
                        workgroup_size: r.setting.workgroup_size,
                        wave_size: r.setting.wave_size,
                        geometry_access: r.setting.geometry_access,
                        atomics: r.setting.atomics,
                        samples: r.setting.samples,
                        sampler: r.setting.sampler.map(|k| k.name().to_string()),
                        accel: r.setting.accel.map(|a| a.to_string()),
                    },
                    rays: r.rays,
                    shadow_rays: r.shadow_rays,
                    gpu_seconds: r.gpu_seconds,
                    wall_seconds: r.wall_seconds,
                    stage_seconds: r
                        .stage_seconds
                        .iter()
                        .map(|(&k, &v)| (k.to_string(), v))
                        .collect(),
                    mrays_per_second: r.mrays_per_second,
                })
                .collect(),
            validation_messages: self.validation_messages.clone(),
        }
    }
}

/// Stages in pipeline order, for the table's columns.
fn stage_order(name: &str) -> usize {
    crate::render::Stage::ALL
        .iter()
        .position(|s| s.name() == name)
        .unwrap_or(usize::MAX)
}
