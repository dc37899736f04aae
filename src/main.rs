//! The `luch` command line: parse, call the library, print the error chain, exit 1 (130 after
//! Ctrl-C, see interrupt.rs).

mod events;
mod interrupt;
mod progress;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{anyhow, bail, Context as _};
use clap::{Parser, Subcommand, ValueEnum};

use events::{EventLog, LogFormat};
use luch::accel::AccelChoice;
use luch::aov::Aov;
use luch::farm::{TileHeader, TileSpec};
use luch::output::ImageFormat;
use luch::profile::{HostSpan, Profile, SceneSummary};
use luch::render::{
    Atomics, FilmAtomics, Flow, Frame, GeometryAccess, OutputEncoding, RenderOptions, Renderer,
};
use luch::scene::{Filter, Sampler, Scene, MAX_DEPTH_LIMIT};
use luch::vk::{
    choose_devices, enumerate_devices, Context, ContextDesc, DeviceSelector, Validation,
};
use serde_json::json;

/// Prints a line on stdout (in a function returning `anyhow::Result`).
macro_rules! say {
    ($($arg:tt)*) => {
        say_line(format_args!($($arg)*))?
    };
}

/// Writes a line on stdout. A closed stdout (`luch render ... | head -1`) is not an error — the
/// work is done and its files are written — but any other failure to write is.
fn say_line(line: std::fmt::Arguments) -> anyhow::Result<()> {
    use std::io::Write as _;
    match writeln!(std::io::stdout(), "{line}") {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(anyhow::Error::new(e).context("writing to stdout"))
        }
        _ => Ok(()),
    }
}

/// Every file a command will write must be writable and distinct: checked before any work, so
/// that a bad path leaves nothing behind.
fn check_outputs(paths: &[PathBuf]) -> anyhow::Result<()> {
    for (i, path) in paths.iter().enumerate() {
        check_output_dir(path)?;
        if path.is_dir() {
            bail!("output {}: is a directory", path.display());
        }
        if paths[..i].contains(path) {
            bail!("output {} is given twice", path.display());
        }
    }
    Ok(())
}

#[derive(Parser)]
#[command(
    name = "luch",
    version,
    about = "A ray tracer whose every stage runs as a Vulkan compute kernel"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file to a PNG or an OpenEXR image, pass by pass (or one tile of it).
    Render(RenderArgs),
    /// Put the tiles of a render (`render --tile I/N`) together into one image.
    Merge(MergeArgs),
    /// Batch ray query: closest (or any) hits of rays from a CSV file, written as CSV.
    Trace(TraceArgs),
    /// Benchmarks: whole renders of the scenes in scenes/bench per stage (suite render), grid
    /// build and ray kernels on meshes (suite grid), or a ladder of single kernels (suite
    /// kernels); medians over repeats, sweeps of settings
    /// (docs/BENCHMARKS.md).
    Bench(BenchArgs),
    /// List every Vulkan device and mark the one `render` would choose.
    Devices {
        /// Device to mark as chosen: an index or a case-insensitive name substring.
        #[arg(long)]
        device: Option<String>,
    },
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (TOML, see docs/scene-format.md).
    scene: PathBuf,
    /// Output image: .png (8-bit, sRGB unless --linear) or .exr (linear float RGB, unclamped).
    #[arg(short, long)]
    output: PathBuf,
    /// Image width in pixels (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    width: Option<u32>,
    /// Image height in pixels (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    height: Option<u32>,
    /// Deepest bounce traced, 0 for camera rays only (overrides the scene).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=MAX_DEPTH_LIMIT as i64))]
    max_depth: Option<u32>,
    /// Smallest weight a secondary ray may carry, in [0, 1] (overrides the scene).
    #[arg(long)]
    min_contribution: Option<f32>,
    /// Vulkan device: an index from `luch devices` or a name substring.
    #[arg(long)]
    device: Option<String>,
    /// Run with the Vulkan validation layer; any validation message fails the render.
    #[arg(long)]
    validate: bool,
    /// Write linear 8-bit values instead of sRGB-encoded ones.
    #[arg(long)]
    linear: bool,
    /// How the film accumulates: fixed-point integer atomics or float atomics.
    #[arg(long, value_enum, default_value_t = FilmArg::Fixed)]
    film: FilmArg,
    /// Pixels per wave (default: chosen from the device's limits).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    wave_size: Option<u32>,
    /// Grid density λ: cells per primitive (Cleary–Wyvill).
    #[arg(long)]
    grid_density: Option<f32>,
    /// Acceleration structure of both levels (grid, bvh, bvh4, bvh8, kdtree, octree), or of each:
    /// top:bvh,mesh:grid
    /// (overrides the scene's [render] accel; default top:bvh,mesh:bvh4).
    #[arg(long, value_parser = parse_accel)]
    accel: Option<AccelChoice>,
    /// Rays each ray queue holds (default: twice the wave size, at least 65536).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    ray_capacity: Option<u32>,
    /// Shadow rays the shadow queue holds (default: ray capacity × lights, at most 2^21).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    shadow_capacity: Option<u32>,
    /// How kernels read geometry, grids and the scene's arrays: auto (on a CPU device uniform
    /// texel buffers; elsewhere descriptor bindings for arrays that fit maxStorageBufferRange,
    /// device addresses for larger ones), texel (texel buffers on any device), descriptor, or
    /// address.
    #[arg(long, default_value = "auto", value_parser = parse_geometry_access)]
    geometry_access: GeometryAccess,
    /// How shade and shadow_test count statistics and reserve queue slots: one global atomic
    /// per event (ray) or per workgroup through shared memory (workgroup).
    #[arg(long, default_value = "ray", value_parser = parse_atomics)]
    atomics: Atomics,
    /// Invocations per workgroup of the ray kernels (default 64).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    workgroup_size: Option<u32>,
    /// Also write an output variable beside the image as <stem>.<NAME>.png and .exr: cells,
    /// tests, intervals, rays, shadow-rays (costs per pixel), normal, depth, albedo (first
    /// hit). Repeat or separate by commas.
    #[arg(long = "aov", value_name = "NAME", value_delimiter = ',', value_parser = parse_aov)]
    aovs: Vec<Aov>,
    /// Write a JSON profile: per frame, wave, bounce and kernel GPU times and queue traffic,
    /// device and scene statistics (docs/profile-format.md).
    #[arg(long, value_name = "PROFILE.json")]
    profile: Option<PathBuf>,
    /// Write the run's timeline in the Chrome trace-event format (Perfetto, chrome://tracing).
    #[arg(long, value_name = "TRACE.json")]
    trace_events: Option<PathBuf>,
    /// Render the frame this many times, 1 to 1000 (for profiling); the image is the last
    /// frame's.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    frames: u32,
    /// N: N×N samples per pixel, one per pass (overrides the scene's `[render] samples`).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=luch::sampling::MAX_SAMPLES as i64))]
    samples: Option<u32>,
    /// Where samples lie: grid, jittered, adaptive or random (overrides `[render] sampler`).
    #[arg(long, value_parser = parse_sampler)]
    sampler: Option<Sampler>,
    /// Adaptive sampling: subdivide where samples differ by more than this in any linear RGB
    /// channel (overrides `[render] aa_threshold`; default 0.1).
    #[arg(long, allow_negative_numbers = true)]
    aa_threshold: Option<f32>,
    /// Adaptive sampling: the deepest subdivision, 1 to 3 (overrides `[render] aa_depth`;
    /// default 3).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=luch::sampling::MAX_AA_DEPTH as i64))]
    aa_depth: Option<u32>,
    /// Reconstruction filter: box, tent, gaussian or mitchell (overrides `[render] filter`).
    #[arg(long, value_parser = parse_filter)]
    filter: Option<Filter>,
    /// Filter radius in pixels (overrides `[render] filter_radius`; default per filter).
    #[arg(long, allow_negative_numbers = true)]
    filter_radius: Option<f32>,
    /// Seed of the random numbers (overrides `[render] seed`; default 0).
    #[arg(long)]
    seed: Option<u32>,
    /// Render only tile I (from 0) of N of the frame, a band of whole rows, into an OpenEXR
    /// tile file (-o tile_I.exr); `luch merge` puts the N tiles together, bit for bit the image
    /// of one render.
    #[arg(long, value_name = "I/N", value_parser = luch::farm::TileSpec::parse)]
    tile: Option<TileSpec>,
    /// Render on several Vulkan devices at once, which take the frame's tiles from one queue:
    /// `all`, or a comma-separated list of indices from `luch devices` and name substrings.
    #[arg(long, value_name = "all|I,J|NAME")]
    devices: Option<String>,
    /// `human` (a progress bar on a terminal, then summary lines) or `json` (one JSON object per
    /// line on stdout: start, progress, done or error).
    #[arg(long, value_enum, default_value_t = LogFormat::Human)]
    log_format: LogFormat,
    /// Side of the square tiles the image is traced in (default: the whole image up to 4
    /// Mpixels, else 2048; with several devices, small enough to give each at least 8).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    tile_size: Option<u32>,
    /// Stop after the pass that crosses this many seconds from the start of rendering; the
    /// image holds the passes done. (Ctrl-C also stops after the current pass and writes the
    /// image, exit code 130; a second Ctrl-C aborts at once and writes nothing more.)
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true, value_parser = parse_seconds)]
    time_limit: Option<f64>,
    /// No progress bar and nothing on stdout; errors (and the line of a Ctrl-C) still go to
    /// stderr. The bar is drawn only when stderr is a terminal.
    #[arg(short, long)]
    quiet: bool,
}

fn parse_seconds(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 => Ok(s),
        _ => Err("must be a positive number of seconds".into()),
    }
}

fn parse_sampler(name: &str) -> Result<Sampler, String> {
    Sampler::ALL
        .into_iter()
        .find(|s| s.name() == name)
        .ok_or_else(|| {
            let names: Vec<_> = Sampler::ALL.iter().map(|s| s.name()).collect();
            format!("unknown sampler {name:?}; one of {}", names.join(", "))
        })
}

fn parse_filter(name: &str) -> Result<Filter, String> {
    Filter::ALL
        .into_iter()
        .find(|f| f.name() == name)
        .ok_or_else(|| {
            let names: Vec<_> = Filter::ALL.iter().map(|f| f.name()).collect();
            format!("unknown filter {name:?}; one of {}", names.join(", "))
        })
}

fn parse_accel(text: &str) -> Result<AccelChoice, String> {
    AccelChoice::parse(text)
}

fn parse_geometry_access(name: &str) -> Result<GeometryAccess, String> {
    GeometryAccess::parse(name).ok_or_else(|| {
        format!("unknown geometry access {name:?}; one of auto, texel, descriptor, address")
    })
}

fn parse_atomics(name: &str) -> Result<Atomics, String> {
    Atomics::parse(name).ok_or_else(|| format!("unknown atomics {name:?}; one of ray, workgroup"))
}

fn parse_aov(name: &str) -> Result<Aov, String> {
    Aov::parse(name).ok_or_else(|| {
        let names: Vec<_> = Aov::ALL.iter().map(|a| a.name()).collect();
        format!("unknown AOV {name:?}; one of {}", names.join(", "))
    })
}

#[derive(clap::Args)]
struct MergeArgs {
    /// The tile files of one render (`luch render --tile I/N`), each tile once, in any order.
    #[arg(required = true, value_name = "TILE.exr")]
    tiles: Vec<PathBuf>,
    /// Output image: .png (the renderer's 8-bit pixels) or .exr (the linear float film).
    #[arg(short, long)]
    output: PathBuf,
    /// `human` (a summary line) or `json` (one JSON object per line on stdout).
    #[arg(long, value_enum, default_value_t = LogFormat::Human)]
    log_format: LogFormat,
    /// Nothing on stdout; errors still go to stderr.
    #[arg(short, long)]
    quiet: bool,
}

#[derive(clap::Args)]
struct TraceArgs {
    /// Scene file, or a bare .obj / .obj.gz mesh (object 0, identity transform).
    #[arg(long)]
    scene: PathBuf,
    /// Rays, one per line: ox,oy,oz,dx,dy,dz[,tmax] (an optional header line is skipped).
    #[arg(long)]
    rays: PathBuf,
    /// Output CSV: t,object,primitive,u,v per ray (a miss is inf,-1,-1,0,0).
    #[arg(short, long)]
    output: PathBuf,
    /// Only whether each ray hits anything before tmax: one 0/1 per ray.
    #[arg(long)]
    any_hit: bool,
    /// Vulkan device: an index from `luch devices` or a name substring.
    #[arg(long)]
    device: Option<String>,
    /// Run with the Vulkan validation layer; any validation message fails the query.
    #[arg(long)]
    validate: bool,
    /// Grid density λ: cells per primitive (Cleary–Wyvill).
    #[arg(long)]
    grid_density: Option<f32>,
    /// Acceleration structure of both levels (grid, bvh, bvh4, bvh8, kdtree, octree), or of each:
    /// top:bvh,mesh:grid
    /// (overrides the scene's [render] accel; default top:bvh,mesh:bvh4).
    #[arg(long, value_parser = parse_accel)]
    accel: Option<AccelChoice>,
    /// How kernels read geometry, grids and the scene's arrays: auto (on a CPU device uniform
    /// texel buffers; elsewhere descriptor bindings for arrays that fit maxStorageBufferRange,
    /// device addresses for larger ones), texel (texel buffers on any device), descriptor, or
    /// address.
    #[arg(long, default_value = "auto", value_parser = parse_geometry_access)]
    geometry_access: GeometryAccess,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// The suite: `render` (whole frames of the scenes in --scenes), `grid` (grid build and
    /// ray kernels on meshes) or `kernels` (one kernel at a time, each adding one cost).
    #[arg(long, default_value = luch::bench::SUITE_RENDER)]
    suite: String,
    /// Timed repetitions per measurement, after one warm-up.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    repeat: u64,
    /// Parameter sweep, KEY=V1,V2,...; may be repeated (every combination is run). Keys:
    /// grid-density, workgroup-size, wave-size, geometry-access, atomics, samples, sampler,
    /// accel (suite render; a mixed accel is written top:bvh+mesh:grid);
    /// grid-density, accel (suite grid: one kind for both levels); none (suite kernels).
    #[arg(long)]
    sweep: Vec<String>,
    /// Largest procedurally generated mesh, in triangles.
    #[arg(long, default_value_t = luch::bench::DEFAULT_MAX_TRIANGLES)]
    max_triangles: usize,
    /// Also write the results as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Directory holding bunny.obj and dragon.obj.gz (suites grid and kernels).
    #[arg(long, default_value = "scenes/meshes")]
    mesh_dir: PathBuf,
    /// Directory of the scene files of suite render (and whitted_1080p.toml of suite kernels).
    #[arg(long, default_value = luch::bench::DEFAULT_SCENES_DIR)]
    scenes: PathBuf,
    /// Suite kernels: run only this rung, by its name (`shade`) or its rays and name
    /// (`bunny random: closest_hit (address)`); may be repeated. For a profiler.
    #[arg(long)]
    rung: Vec<String>,
    /// Vulkan device: an index from `luch devices` or a name substring.
    #[arg(long)]
    device: Option<String>,
}

#[derive(Clone, Copy, ValueEnum)]
enum FilmArg {
    Fixed,
    Float,
}

fn selector(device: &Option<String>) -> DeviceSelector {
    device
        .as_deref()
        .map(DeviceSelector::parse)
        .unwrap_or_default()
}

/// Why a render stopped before its planned passes and frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stop {
    TimeLimit,
    Interrupted,
}

/// How `luch render` ended, when it wrote its outputs.
enum Outcome {
    Done,
    /// Ctrl-C: exit with [`interrupt::EXIT_INTERRUPTED`].
    Interrupted,
}

/// What the passes of `frame` hold: "1 sample per pixel", "3 samples per pixel", or for the
/// adaptive sampler "2 adaptive levels".
fn samples_per_pixel(frame: &Frame) -> String {
    let n = frame.passes;
    let s = if n == 1 { "" } else { "s" };
    if frame.adaptive {
        format!("{n} adaptive level{s}")
    } else {
        format!("{n} sample{s} per pixel")
    }
}

/// What the summary line says about passes and frames: nothing for a whole one-pass render.
fn samples_note(frame: &Frame, frames_done: u32, frames: u32, stop: Option<Stop>) -> String {
    let mut parts = Vec::new();
    if frame.passes < frame.passes_planned {
        parts.push(format!(
            "{} of {} passes: {}",
            frame.passes,
            frame.passes_planned,
            samples_per_pixel(frame)
        ));
    } else if frame.passes_planned > 1 {
        parts.push(samples_per_pixel(frame));
    }
    if frames_done < frames {
        parts.push(format!("frame {frames_done} of {frames}"));
    }
    match stop {
        Some(Stop::TimeLimit) => parts.push("stopped at the time limit".into()),
        Some(Stop::Interrupted) => parts.push("interrupted".into()),
        None => {}
    }
    parts.join(", ")
}

fn render(args: RenderArgs, log: Option<&EventLog>) -> anyhow::Result<Outcome> {
    // Before anything else, so that a Ctrl-C during setup still ends with an image.
    let interrupt = interrupt::Interrupt::install()?;
    let format = ImageFormat::of_path(&args.output).ok_or_else(|| {
        anyhow!(
            "output {}: only .png and .exr are supported",
            args.output.display()
        )
    })?;
    if args.tile.is_some() && format != ImageFormat::Exr {
        bail!(
            "output {}: a tile (--tile) is written as an OpenEXR tile file; name it .exr and \
             assemble the tiles with `luch merge`",
            args.output.display()
        );
    }
    if args.device.is_some() && args.devices.is_some() {
        bail!("--device and --devices: give one of them");
    }
    // Each AOV once, in the order first asked for.
    let mut aovs = Vec::new();
    for aov in &args.aovs {
        if !aovs.contains(aov) {
            aovs.push(*aov);
        }
    }
    let mut outputs = vec![args.output.clone()];
    outputs.extend(args.profile.clone());
    outputs.extend(args.trace_events.clone());
    // A tile keeps its AOVs inside; `luch merge` writes them beside the image.
    if args.tile.is_none() {
        for &aov in &aovs {
            outputs.push(luch::aov::aov_path(&args.output, aov, "png"));
            outputs.push(luch::aov::aov_path(&args.output, aov, "exr"));
        }
    }
    check_outputs(&outputs)?;
    let mut host_spans = Vec::new();
    let mut scene = HostSpan::time(&mut host_spans, "scene load", || Scene::load(&args.scene))?;
    if let Some(w) = args.width {
        scene.camera.width = w;
    }
    if let Some(h) = args.height {
        scene.camera.height = h;
    }
    if let Some(d) = args.max_depth {
        scene.render.max_depth = d;
    }
    if let Some(m) = args.min_contribution {
        if !(0.0..=1.0).contains(&m) {
            bail!("invalid --min-contribution {m}: must be in [0, 1]");
        }
        scene.render.min_contribution = m;
    }
    let sampling = &mut scene.render.sampling;
    sampling.samples = args.samples.unwrap_or(sampling.samples);
    sampling.sampler = args.sampler.unwrap_or(sampling.sampler);
    sampling.filter = args.filter.unwrap_or(sampling.filter);
    sampling.filter_radius = args.filter_radius.or(sampling.filter_radius);
    sampling.seed = args.seed.unwrap_or(sampling.seed);
    sampling.aa_threshold = args.aa_threshold.unwrap_or(sampling.aa_threshold);
    sampling.aa_depth = args.aa_depth.unwrap_or(sampling.aa_depth);
    if let Some(msg) = sampling.error() {
        bail!("invalid sampling: {msg}");
    }
    let window = args
        .tile
        .map(|t| t.window(scene.camera.width, scene.camera.height))
        .transpose()?;
    let selectors: Vec<DeviceSelector> = match &args.devices {
        Some(text) => choose_devices(text, &enumerate_devices()?)?
            .into_iter()
            .map(DeviceSelector::Index)
            .collect(),
        None => vec![selector(&args.device)],
    };
    let contexts = HostSpan::time(&mut host_spans, "device open", || {
        selectors
            .iter()
            .map(|s| open_context_on(s.clone(), args.validate))
            .collect::<anyhow::Result<Vec<_>>>()
    })?;
    let options = RenderOptions {
        film: match args.film {
            FilmArg::Fixed => FilmAtomics::FixedPoint,
            FilmArg::Float => FilmAtomics::Float,
        },
        encoding: if args.linear {
            OutputEncoding::Linear
        } else {
            OutputEncoding::Srgb
        },
        wave_size: args.wave_size,
        ray_capacity: args.ray_capacity,
        shadow_capacity: args.shadow_capacity,
        grid_density: args.grid_density,
        accel: args.accel,
        workgroup_size: args.workgroup_size,
        aov: !aovs.is_empty(),
        geometry_access: args.geometry_access,
        binding_limit: None,
        atomics: args.atomics,
        tile_size: args.tile_size,
        window,
        devices: contexts.len() as u32,
    };
    let renderers = new_renderers(&contexts, &scene, options)?;
    let device_names: Vec<String> = contexts.iter().map(|c| c.info.name.clone()).collect();
    let device_label = device_names.join(" + ");
    let mut profile = (args.profile.is_some() || args.trace_events.is_some()).then(|| {
        let infos: Vec<_> = contexts.iter().map(|c| c.info.clone()).collect();
        let mut p = Profile::shared(
            &infos,
            &SceneSummary::new(&scene, &args.scene),
            &renderers[0],
        );
        for span in host_spans {
            p.add_host_span(span);
        }
        for (d, r) in (1..).zip(&renderers[1..]) {
            for span in r.setup_spans() {
                p.add_host_span(HostSpan {
                    device: d,
                    ..span.clone()
                });
            }
        }
        p
    });
    let passes = renderers[0].passes();
    let tile_text = args.tile.map(|t| format!("{}/{}", t.index, t.count));
    if let Some(log) = log {
        let w = renderers[0].window();
        log.emit(
            "start",
            json!({
                "scene": args.scene.display().to_string(),
                "output": args.output.display().to_string(),
                "width": scene.camera.width,
                "height": scene.camera.height,
                "window": [w.x, w.y, w.width, w.height],
                "devices": device_names,
                "passes": passes,
                "frames": args.frames,
            }),
        )?;
    }
    let bar = progress::PassBar::new(passes, args.frames, args.quiet || log.is_some());
    interrupt.notify_through(bar.bar());
    let started = Instant::now();
    let mut stop = None;
    let mut frames_done = 0;
    let mut last = None;
    let mut log_error = None;
    for i in 0..args.frames {
        let frame = luch::render::render_shared(&renderers, &mut |p| {
            bar.update(i, p);
            if let (Some(log), None) = (log, &log_error) {
                log_error = log
                    .emit(
                        "progress",
                        json!({
                            "frame": i,
                            "pass": p.passes_done,
                            "passes": p.passes,
                            "rays": p.rays,
                            "shadow_rays": p.shadow_rays,
                            "seconds": p.seconds,
                        }),
                    )
                    .err();
            }
            let more = p.passes_done < p.passes || i + 1 < args.frames;
            if interrupt.requested() {
                stop = Some(Stop::Interrupted);
                Flow::Stop
            } else if log_error.is_some() {
                Flow::Stop
            } else if more
                && args
                    .time_limit
                    .is_some_and(|limit| started.elapsed().as_secs_f64() >= limit)
            {
                stop = Some(Stop::TimeLimit);
                Flow::Stop
            } else {
                Flow::Continue
            }
        });
        let frame = match frame {
            Ok(frame) => frame,
            Err(e) => {
                bar.finish();
                return Err(e.into());
            }
        };
        if let Some(e) = log_error {
            bar.finish();
            return Err(e);
        }
        frames_done += 1;
        if let Some(p) = profile.as_mut() {
            p.add_frame(&frame.stats);
        }
        last = Some(frame);
        if stop.is_some() {
            break;
        }
    }
    bar.finish();
    let frame = last.context("no frame rendered")?;
    for context in &contexts {
        check_validation(context)?;
    }
    let mut written = Vec::new();
    let mut aov_lines = Vec::new();
    match args.tile {
        Some(spec) => {
            let key = luch::farm::RenderKey::new(&scene, &options, &aovs);
            let header = TileHeader::new(&args.scene, &key, spec, &frame, &aovs, &device_label);
            HostSpan::time(&mut written, "write tile", || {
                luch::farm::write_tile(&args.output, &header, &frame)
            })?;
        }
        None => {
            HostSpan::time(
                &mut written,
                &format!("write {}", format.extension()),
                || luch::output::write_image(&frame, &args.output, format),
            )?;
            for &aov in &aovs {
                let out =
                    HostSpan::time(&mut written, &format!("write aov {}", aov.name()), || {
                        luch::aov::write_aov(&frame, aov, &args.output)
                    })?;
                aov_lines.push(out.summary());
            }
        }
    }
    if let Some(p) = profile.as_mut() {
        for span in written {
            p.add_host_span(span);
        }
    }
    let mut summary = frame
        .stats
        .summary(&device_label, frame.width, frame.height);
    if let Some(t) = &tile_text {
        summary += &format!(
            " | tile {t} of {}x{}",
            frame.image_width, frame.image_height
        );
    }
    let note = samples_note(&frame, frames_done, args.frames, stop);
    if !note.is_empty() {
        summary += &format!(" | {note}");
    }
    let mut lines = vec![summary];
    lines.extend(aov_lines);
    if let (Some(path), Some(p)) = (&args.profile, &profile) {
        p.write(path)?;
        lines.push(format!("profile | {}", path.display()));
    }
    if let (Some(path), Some(p)) = (&args.trace_events, &profile) {
        p.write_trace_events(path)?;
        lines.push(format!("trace events | {}", path.display()));
    }
    let interrupted = stop == Some(Stop::Interrupted) || interrupt.requested();
    match log {
        Some(log) => log.emit(
            "done",
            json!({
                "output": args.output.display().to_string(),
                "passes": frame.passes,
                "passes_planned": frame.passes_planned,
                "frames": frames_done,
                "rays": frame.stats.rays(),
                "shadow_rays": frame.stats.shadow_rays(),
                "gpu_ms": frame.stats.gpu_seconds().map(|s| s * 1e3),
                "render_s": frame.stats.wall_seconds,
                "mrays_per_s": frame.stats.mrays_per_second(),
                "stopped": match (interrupted, stop) {
                    (true, _) => Some("interrupted"),
                    (false, Some(Stop::TimeLimit)) => Some("time limit"),
                    _ => None,
                },
            }),
        )?,
        None if !args.quiet => {
            for line in lines {
                say!("{line}");
            }
        }
        None => {}
    }
    // A Ctrl-C while the outputs were written counts too: the run was interrupted.
    if interrupted {
        let frames = if args.frames > 1 {
            format!(" in frame {frames_done} of {}", args.frames)
        } else {
            String::new()
        };
        eprintln!(
            "interrupted after {} of {} passes{frames}: {}",
            frame.passes,
            frame.passes_planned,
            samples_per_pixel(&frame)
        );
        return Ok(Outcome::Interrupted);
    }
    Ok(Outcome::Done)
}

/// A renderer of `scene` on each context, set up side by side (each device compiles its own
/// pipelines and takes its own upload).
fn new_renderers(
    contexts: &[Arc<Context>],
    scene: &Scene,
    options: RenderOptions,
) -> anyhow::Result<Vec<Renderer>> {
    if let [context] = contexts {
        return Ok(vec![Renderer::new(context, scene, options)?]);
    }
    let build = |options: RenderOptions| -> anyhow::Result<Vec<Renderer>> {
        std::thread::scope(|s| {
            let handles: Vec<_> = contexts
                .iter()
                .map(|c| s.spawn(move || Renderer::new(c, scene, options)))
                .collect();
            handles
                .into_iter()
                .zip(contexts)
                .map(|(h, c)| {
                    h.join()
                        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
                        .with_context(|| format!("device {}", c.info.name))
                })
                .collect()
        })
    };
    let renderers = build(options)?;
    // Devices whose binding limits differ choose different default tiles; all must trace the
    // same ones, so they take the smallest side any chose.
    if renderers.iter().any(|r| r.tiles() != renderers[0].tiles()) {
        let side = renderers
            .iter()
            .filter_map(|r| r.tiles().first().map(|t| t.width.max(t.height)))
            .min();
        drop(renderers);
        return build(RenderOptions {
            tile_size: side,
            ..options
        });
    }
    Ok(renderers)
}

fn merge(args: MergeArgs, log: Option<&EventLog>) -> anyhow::Result<()> {
    let format = ImageFormat::of_path(&args.output).ok_or_else(|| {
        anyhow!(
            "output {}: only .png and .exr are supported",
            args.output.display()
        )
    })?;
    let mut outputs = vec![args.output.clone()];
    // The AOVs the tiles hold are written beside the image; known once the headers are read.
    let headers = args
        .tiles
        .iter()
        .map(|p| luch::farm::read_header(p))
        .collect::<luch::Result<Vec<_>>>()?;
    for name in headers.first().map(|h| h.aovs.clone()).unwrap_or_default() {
        if let Some(aov) = luch::aov::Aov::parse(&name) {
            outputs.push(luch::aov::aov_path(&args.output, aov, "png"));
            outputs.push(luch::aov::aov_path(&args.output, aov, "exr"));
        }
    }
    check_outputs(&outputs)?;
    if args.tiles.contains(&args.output) {
        bail!("output {} is one of the tiles", args.output.display());
    }
    if let Some(log) = log {
        log.emit(
            "start",
            json!({
                "command": "merge",
                "tiles": args.tiles.len(),
                "output": args.output.display().to_string(),
            }),
        )?;
    }
    let started = Instant::now();
    let merged = luch::farm::merge(&args.tiles)?;
    let frame = &merged.frame;
    luch::output::write_image(frame, &args.output, format)?;
    let mut lines = vec![format!(
        "merged {} tiles | {}x{} | {} | {:.2} s",
        merged.header.tiles,
        frame.width,
        frame.height,
        args.output.display(),
        started.elapsed().as_secs_f64()
    )];
    for &aov in &merged.aovs {
        lines.push(luch::aov::write_aov(frame, aov, &args.output)?.summary());
    }
    match log {
        Some(log) => log.emit(
            "done",
            json!({
                "command": "merge",
                "output": args.output.display().to_string(),
                "tiles": merged.header.tiles,
                "width": frame.width,
                "height": frame.height,
                "passes": frame.passes,
                "merge_s": started.elapsed().as_secs_f64(),
            }),
        )?,
        None if !args.quiet => {
            for line in lines {
                say!("{line}");
            }
        }
        None => {}
    }
    Ok(())
}

fn open_context(device: &Option<String>, validate: bool) -> anyhow::Result<Arc<Context>> {
    open_context_on(selector(device), validate)
}

fn open_context_on(device: DeviceSelector, validate: bool) -> anyhow::Result<Arc<Context>> {
    Ok(Arc::new(Context::new(&ContextDesc {
        device,
        validation: if validate {
            Validation::Required
        } else {
            Validation::Off
        },
    })?))
}

/// With `--validate`, any validation message fails the command.
fn check_validation(context: &Context) -> anyhow::Result<()> {
    let messages = context.validation_messages();
    if !messages.is_empty() {
        bail!(
            "{} validation message(s); first: {}",
            messages.len(),
            messages[0]
        );
    }
    Ok(())
}

fn check_output_dir(output: &std::path::Path) -> anyhow::Result<()> {
    if let Some(dir) = output.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !dir.is_dir() {
            bail!(
                "output {}: directory {} does not exist",
                output.display(),
                dir.display()
            );
        }
    }
    Ok(())
}

fn trace(args: TraceArgs) -> anyhow::Result<()> {
    check_output_dir(&args.output)?;
    let text =
        std::fs::read_to_string(&args.rays).with_context(|| args.rays.display().to_string())?;
    let rays = luch::query::parse_rays(&text, &args.rays)?;
    let scene = Scene::load_any(&args.scene)?;
    let context = open_context(&args.device, args.validate)?;
    let options = RenderOptions {
        grid_density: args.grid_density,
        accel: args.accel,
        geometry_access: args.geometry_access,
        ..Default::default()
    };
    let renderer = Renderer::new(&context, &scene, options)?;
    let hits = renderer.intersect(&rays, args.any_hit)?;
    check_validation(&context)?;
    let csv = if args.any_hit {
        luch::query::format_any_hits(&hits)
    } else {
        luch::query::format_hits(&hits)
    };
    luch::query::write_atomically(&args.output, &csv)?;
    Ok(())
}

fn bench(args: BenchArgs) -> anyhow::Result<()> {
    if let Some(json) = &args.json {
        check_output_dir(json)?;
    }
    let options = luch::bench::BenchOptions {
        suite: args.suite,
        repeat: args.repeat as usize,
        sweep: args
            .sweep
            .iter()
            .map(|s| luch::bench::parse_sweep(s))
            .collect::<luch::Result<Vec<_>>>()?,
        max_triangles: args.max_triangles,
        mesh_dir: args.mesh_dir,
        scenes_dir: args.scenes,
        rungs: args.rung,
        device: selector(&args.device),
        ..Default::default()
    };
    let report = luch::bench::run(&options)?;
    say!("{}", report.table().trim_end());
    if let Some(json) = &args.json {
        luch::query::write_atomically(json, &report.json()?)?;
    }
    Ok(())
}

fn devices(device: Option<String>) -> anyhow::Result<()> {
    let devices = enumerate_devices()?;
    let chosen = selector(&device).choose(&devices).ok().map(|d| d.index);
    if devices.is_empty() {
        bail!("no Vulkan device found; install a driver, e.g. `apt-get install mesa-vulkan-drivers` on Debian/Ubuntu");
    }
    for d in &devices {
        let mark = if Some(d.index) == chosen { "*" } else { " " };
        say!(
            "{mark} {}: {} ({}), driver {}, Vulkan {}",
            d.index,
            d.name,
            d.type_name(),
            d.driver,
            luch::vk::version_string(d.api_version)
        );
        say!(
            "      maxStorageBufferRange {} MiB, maxUniformBufferRange {} KiB, push constants {} B, \
             workgroups {:?} x {} invocations, subgroup {}, timestamps {}, float atomics {}",
            d.max_storage_buffer_range >> 20,
            d.max_uniform_buffer_range >> 10,
            d.max_push_constants_size,
            d.max_compute_workgroup_count,
            d.max_compute_workgroup_invocations,
            d.subgroup_size,
            d.timestamp_period_ns
                .map(|p| format!("{p} ns/tick"))
                .unwrap_or_else(|| "none".into()),
            if d.float_atomics { "yes" } else { "no" },
        );
        if let Some(reason) = d.unusable_reason() {
            say!("      unusable: {reason}");
        }
    }
    if chosen.is_none() {
        selector(&device)
            .choose(&devices)
            .context("choosing a device")?;
    }
    Ok(())
}

/// Prints log records at warning level and above to stderr (validation messages among them).
struct StderrLogger;

impl log::Log for StderrLogger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::Level::Warn
    }
    fn log(&self, record: &log::Record) {
        if self.enabled(record.metadata()) {
            eprintln!(
                "{}: {}",
                record.level().as_str().to_lowercase(),
                record.args()
            );
        }
    }
    fn flush(&self) {}
}

fn main() -> ExitCode {
    let _ = log::set_logger(&StderrLogger).map(|()| log::set_max_level(log::LevelFilter::Warn));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            eprintln!("error: no command given; see `luch --help`");
            return ExitCode::FAILURE;
        }
        Err(e) => {
            // clap's message up to its usage block, on one line.
            let text = e.to_string();
            let message: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            eprintln!("{}", message.join(" "));
            return ExitCode::FAILURE;
        }
    };
    // With `--log-format json` an error is also an `error` event on stdout.
    let (json_log, tile) = match &cli.command {
        Command::Render(a) => (
            a.log_format == LogFormat::Json,
            a.tile.map(|t| format!("{}/{}", t.index, t.count)),
        ),
        Command::Merge(a) => (a.log_format == LogFormat::Json, None),
        _ => (false, None),
    };
    let log = json_log.then(|| EventLog::new(Instant::now(), tile));
    let result = match cli.command {
        Command::Render(args) => render(args, log.as_ref()),
        Command::Merge(args) => merge(args, log.as_ref()).map(|()| Outcome::Done),
        Command::Trace(args) => trace(args).map(|()| Outcome::Done),
        Command::Bench(args) => bench(args).map(|()| Outcome::Done),
        Command::Devices { device } => devices(device).map(|()| Outcome::Done),
    };
    match result {
        Ok(Outcome::Done) => ExitCode::SUCCESS,
        Ok(Outcome::Interrupted) => ExitCode::from(interrupt::EXIT_INTERRUPTED),
        Err(e) => {
            let message = format!("{e:#}").replace('\n', " ");
            if let Some(log) = &log {
                let _ = log.emit("error", json!({ "message": message }));
            }
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
