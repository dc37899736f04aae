//! End-to-end tests of the profiling instruments of `luch render` and of `luch bench --suite
//! render`, against docs/profile-format.md: `--profile` (structure, dispatch counts, times,
//! conservation of rays per wave and bounce, agreement with the summary line), `--trace-events`
//! (one GPU slice per dispatch, host slices, queue counters, thread names), `--aov` (files,
//! sizes, EXR contents against the profile), `--workgroup-size`, `--frames`, and that none of
//! them changes the beauty image.
//!
//! The files are read into the library's own types (`luch::profile::schema`,
//! `luch::profile::trace_schema`, `luch::bench::schema`), which refuse fields they do not name;
//! each file must also read back to the same JSON, so the types hold all of it, in its order.
//!
//! Bad input must give exactly one non-empty line on stderr starting with `error`, exit code 1,
//! and no output file.
//!
//! Tests that need a Vulkan device (lavapipe is enough) print a note and pass when there is
//! none, unless the environment variable `CI` is `true`, where they fail.

mod cli_support;

use std::collections::{BTreeMap, BTreeSet};
use std::ffi::OsStr;
use std::path::Path;

use luch::aov::Aov;
use luch::bench::BenchJson;
use luch::profile::schema::{Counters, Frame, GpuClock, Profile, Settings, Span, Wave};
use luch::profile::trace_schema::{Category, EventArgs, Phase, Trace, TraceEvent};
use luch::render::{dispatches_per_wave, Atomics, FilmAtomics, GeometryAccess, Stage};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

use cli_support::{
    assert_contains, assert_error_line, entries, luch, png_file_size, require_device, Run, TempDir,
};

// ---------------------------------------------------------------------------------------------
// Helpers

/// Asserts the failure contract and that `dir` is empty afterwards; returns the error line.
fn assert_failed_leaving_nothing(run: &Run, dir: &Path) -> String {
    let line = assert_error_line(run);
    assert_eq!(
        entries(dir),
        Vec::<String>::new(),
        "files left in {} after a failed run:\n{}",
        dir.display(),
        run.describe()
    );
    line
}

/// Reads `path` as a `T`, and checks that `T` writes back the same JSON, keys in the same
/// order: nothing in the file is outside the schema. Returns the file's top-level keys too.
fn read_as<T: DeserializeOwned + Serialize>(path: &Path) -> (T, Vec<String>) {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let typed: T = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} does not read as its schema: {e}", path.display()));
    let raw: Value = serde_json::from_str(&text).expect("JSON");
    let again = serde_json::to_value(&typed).expect("serialise");
    assert!(
        serde_json::to_string(&again).ok() == serde_json::to_string(&raw).ok(),
        "{} does not read back to the same JSON",
        path.display()
    );
    let keys = raw
        .as_object()
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default();
    (typed, keys)
}

/// Reads a profile; its top-level keys are in the documented order.
fn read_profile(path: &Path) -> Profile {
    let (profile, keys) = read_as::<Profile>(path);
    let top = [
        "format",
        "version",
        "luch_version",
        "device",
        "devices",
        "scene",
        "settings",
        "host",
        "frames",
    ];
    assert_eq!(keys, top, "top-level keys missing or out of order");
    profile
}

/// Asserts that `files` are byte-identical to `reference`.
fn assert_same_bytes(reference: &Path, files: &[&Path]) {
    let want = std::fs::read(reference).expect("read reference image");
    for file in files {
        let got = std::fs::read(file).expect("read image");
        assert!(
            got == want,
            "{} differs from {}",
            file.display(),
            reference.display()
        );
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * (1.0 + a.abs().max(b.abs()))
}

/// A time that this device (with timestamps) must have written.
fn ms(t: Option<f64>, what: &str) -> f64 {
    t.unwrap_or_else(|| panic!("{what} is null on a device with timestamps"))
}

/// The numbers of the summary line: rays per bounce and shadow rays.
fn summary_counts(stdout: &str) -> (Vec<u64>, u64) {
    let line = stdout
        .lines()
        .find(|l| l.contains("rays per bounce "))
        .unwrap_or_else(|| panic!("no summary line in:\n{stdout}"));
    let rest = line.split("rays per bounce ").nth(1).unwrap();
    let (bounces, rest) = rest.split_once(" + ").expect("`A/B/C + S shadow`");
    let shadow = rest.split_once(" shadow").expect("`S shadow`").0;
    let per_bounce = bounces
        .split('/')
        .map(|n| n.parse().expect("per-bounce count"))
        .collect();
    (per_bounce, shadow.parse().expect("shadow count"))
}

/// The summary line's Mrays/s figure.
fn summary_mrays(stdout: &str) -> f64 {
    let line = stdout
        .lines()
        .find(|l| l.contains("rays per bounce "))
        .expect("summary line");
    let before = line.split(" Mrays/s").next().unwrap();
    before
        .rsplit(' ')
        .next()
        .unwrap()
        .parse()
        .expect("Mrays/s figure")
}

// ---------------------------------------------------------------------------------------------
// The scene: a checkered floor plane, a mirror sphere, a glass sphere that also reflects (so a
// hit may spawn two rays), two lights, sky visible above the horizon.

const WIDTH: u32 = 64;
const HEIGHT: u32 = 48;
const MAX_DEPTH: usize = 3;
const LIGHTS: u64 = 2;

const SCENE: &str = r#"background = [0.1, 0.2, 0.4]
ambient = [0.1, 0.1, 0.1]

[camera]
position = [0.0, 1.0, 6.0]
look_at = [0.0, 0.5, 0.0]
fov = 45.0
width = 64
height = 48

[render]
max_depth = 3

[[lights]]
position = [5.0, 5.0, 5.0]
intensity = 0.8

[[lights]]
position = [-4.0, 6.0, 2.0]
color = [1.0, 0.9, 0.8]
intensity = 0.6

[materials.floor]
checker = { colors = [[1.0, 1.0, 1.0], [0.2, 0.2, 0.2]], size = 1.0 }
diffuse = 0.8

[materials.mirror]
color = [0.8, 0.8, 0.8]
diffuse = 0.2
specular = 0.5
reflectivity = 0.8

[materials.glass]
color = [1.0, 1.0, 1.0]
diffuse = 0.05
specular = 0.5
reflectivity = 0.2
transmissivity = 0.8
ior = 1.5

[[objects]]
type = "plane"
point = [0.0, -1.0, 0.0]
normal = [0.0, 1.0, 0.0]
material = "floor"

[[objects]]
type = "sphere"
center = [-1.0, 0.0, 0.0]
radius = 1.0
material = "mirror"

[[objects]]
type = "sphere"
center = [1.2, 0.2, 1.0]
radius = 0.8
material = "glass"
"#;

/// A second, different small scene for the bench: one diffuse sphere over a plane, one light.
const SCENE_B: &str = r#"background = [0.0, 0.0, 0.0]
ambient = [0.2, 0.2, 0.2]

[camera]
position = [0.0, 0.5, 5.0]
look_at = [0.0, 0.0, 0.0]
width = 64
height = 48

[render]
max_depth = 2

[[lights]]
position = [3.0, 5.0, 5.0]

[materials.red]
color = [1.0, 0.1, 0.1]
reflectivity = 0.3

[[objects]]
type = "plane"
point = [0.0, -1.0, 0.0]
normal = [0.0, 1.0, 0.0]

[[objects]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "red"
"#;

/// Renders `scene` to `out` with `extra` arguments; asserts success.
fn render(scene: &Path, out: &Path, extra: &[&str]) -> Run {
    let mut args: Vec<&OsStr> = vec![
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        out.as_os_str(),
    ];
    args.extend(extra.iter().map(OsStr::new));
    let run = luch(args);
    run.assert_ok();
    run
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("UTF-8 temp path")
}

/// A stage's name, as the profile writes it.
fn name(stage: Stage) -> &'static str {
    stage.name()
}

// ---------------------------------------------------------------------------------------------
// The profile's checks, shared by the tests.

/// What a test expects of a profile.
struct Expect<'a> {
    scene_path: &'a Path,
    workgroup_size: u32,
    wave_size: Option<u32>,
    ray_capacity: Option<u32>,
    frames: usize,
    aov: &'a [&'a str],
}

impl Default for Expect<'_> {
    fn default() -> Self {
        Expect {
            scene_path: Path::new(""),
            workgroup_size: 64,
            wave_size: None,
            ray_capacity: None,
            frames: 1,
            aov: &[],
        }
    }
}

/// Checks everything docs/profile-format.md promises of a profile of a render of `SCENE`,
/// including agreement with the run's summary line (which describes the last frame).
fn check_profile(p: &Profile, run: &Run, expect: &Expect, listing: &str) {
    assert_eq!(p.format, luch::profile::schema::PROFILE_FORMAT);
    assert_eq!(p.version, luch::profile::PROFILE_VERSION);
    assert_eq!(p.luch_version, env!("CARGO_PKG_VERSION"));

    // Device.
    let device = &p.device;
    let chosen = listing
        .lines()
        .find(|l| l.starts_with('*'))
        .expect("chosen device");
    assert_contains(chosen, &device.name);
    assert_contains(chosen, &device.driver);
    assert_contains(chosen, &device.api_version);
    // `type` is spelt as `luch devices` prints it.
    let kind = serde_json::to_value(device.device_type).expect("serialise");
    let kind = kind.as_str().expect("type is a string");
    assert_contains(chosen, &format!("{} ({kind})", device.name));
    assert!(
        run.stdout.starts_with(&format!("{} | ", device.name)),
        "summary does not start with the device name {:?}:\n{}",
        device.name,
        run.stdout
    );
    assert!(device.subgroup_size >= 1);
    // Lavapipe (and every device this is tested on) has timestamps.
    assert!(
        device.timestamp_period_ns.is_some_and(|t| t > 0.0),
        "timestamp_period_ns must be a positive number on this device"
    );
    assert!(device.timestamp_valid_bits > 0);
    let l = &device.limits;
    let sizes = [
        l.max_storage_buffer_range,
        l.max_uniform_buffer_range,
        l.max_push_constants_size,
        l.max_compute_workgroup_invocations,
    ];
    let xyz = l
        .max_compute_workgroup_count
        .iter()
        .chain(&l.max_compute_workgroup_size);
    assert!(sizes.iter().chain(xyz).all(|&n| n > 0), "limits {l:?}");

    // Scene.
    let scene = &p.scene;
    assert_eq!(scene.path, path_str(expect.scene_path));
    assert_eq!((scene.width, scene.height), (WIDTH, HEIGHT));
    assert_eq!(scene.max_depth as usize, MAX_DEPTH);
    assert_eq!(scene.min_contribution, 1.0 / 256.0);
    let objects = &scene.objects;
    assert_eq!(
        (
            objects.spheres,
            objects.planes,
            objects.triangles,
            objects.mesh_instances
        ),
        (2, 1, 0, 0)
    );
    assert_eq!(scene.lights as u64, LIGHTS);
    assert_eq!(scene.mesh_triangles, 0);
    assert!(scene.mesh_grids.is_empty());
    // The default accelerators, the binary BVH on top and the 4-wide one in meshes
    // (docs/BENCHMARKS.md); a grid's own record is profile_scene_statistics_count_meshes_once's.
    assert_eq!(scene.accel, "top:bvh,mesh:bvh4");
    let top = &scene.top_accel;
    assert_eq!(top.kind, "bvh");
    // The two spheres are offered to the BVH (the plane is unbounded and may or may not be
    // counted as offered), each in one leaf.
    assert!(top.primitives >= 2, "{top:?}");
    assert_eq!(top.references, 2, "each sphere in one leaf: {top:?}");
    assert!(top.nodes >= 1 && top.depth <= 32, "{top:?}");
    // 32-byte nodes and 4-byte references.
    assert_eq!(top.bytes, 32 * top.nodes + 4 * top.references);
    assert!(top.build_ms >= 0.0);
    assert_eq!(scene.top_grid.cells, 0, "no grid at either level");
    assert!(scene.geometry_bytes >= top.bytes);
    assert!(!scene.buffers.is_empty());
    let mut names = BTreeSet::new();
    for b in &scene.buffers {
        assert!(!b.name.is_empty());
        assert!(b.bytes > 0, "buffer {b:?}");
        assert!(names.insert(&b.name), "duplicate buffer {b:?}");
    }

    // Settings. A small scene reads every geometry array through its descriptor binding.
    let settings = &p.settings;
    assert_eq!(settings.geometry_access, GeometryAccess::Auto);
    assert_eq!(settings.atomics, Atomics::PerRay);
    assert!(settings.addressed_arrays.is_empty());
    assert_eq!(settings.film, FilmAtomics::FixedPoint);
    assert_eq!(settings.grid_density, 3.0);
    assert_eq!(settings.workgroup_size, expect.workgroup_size);
    if let Some(w) = expect.wave_size {
        assert_eq!(settings.wave_size, w);
    }
    if let Some(c) = expect.ray_capacity {
        assert_eq!(settings.ray_capacity, c);
    }
    assert!(settings.wave_size >= 1 && settings.wave_size <= settings.ray_capacity);
    assert!(settings.shadow_capacity >= 1);
    assert_eq!(settings.aov, !expect.aov.is_empty());

    // Host spans outside the frames, in start order.
    let mut want_host: Vec<String> = [
        "scene load",
        "device open",
        "accel build",
        "upload",
        "pipelines",
        "write png",
    ]
    .iter()
    .map(|n| n.to_string())
    .collect();
    want_host.extend(expect.aov.iter().map(|a| format!("write aov {a}")));
    let host_names: Vec<&str> = p.host.iter().map(|h| h.name.as_str()).collect();
    assert_eq!(host_names, want_host, "host spans");
    check_spans(&p.host, "host");

    // Frames.
    assert_eq!(p.frames.len(), expect.frames, "one object per frame");
    for (i, frame) in p.frames.iter().enumerate() {
        assert_eq!(frame.index, i);
        check_frame(frame, settings, expect);
    }
    let first = &p.frames[0];
    for frame in &p.frames {
        let totals = |f: &Frame| {
            (
                f.rays,
                f.shadow_rays,
                f.dropped,
                f.waves,
                f.retraced_waves,
                f.dispatch_count,
            )
        };
        assert_eq!(
            totals(frame),
            totals(first),
            "frames differ in their totals"
        );
        assert_eq!(bounce_counts(frame), bounce_counts(first));
        assert_eq!(untimed_waves(frame), untimed_waves(first));
    }

    // The summary line describes the last frame.
    check_summary(&p.frames[p.frames.len() - 1], &run.stdout);
}

/// A frame's counters per bounce, without the times.
fn bounce_counts(frame: &Frame) -> Vec<(usize, Counters)> {
    frame
        .bounces
        .iter()
        .map(|b| (b.bounce, b.counters))
        .collect()
}

/// A frame's wave log, without the times.
fn untimed_waves(frame: &Frame) -> Vec<Wave> {
    frame
        .wave_log
        .iter()
        .map(|w| Wave {
            gpu_ms: None,
            ..w.clone()
        })
        .collect()
}

/// The summary line's rays per bounce, shadow rays and Mrays/s are the frame's. It lists the
/// bounces up to the last one that traced a ray.
fn check_summary(frame: &Frame, stdout: &str) {
    let (per_bounce, shadow) = summary_counts(stdout);
    assert!(
        !per_bounce.is_empty() && per_bounce.len() <= frame.bounces.len(),
        "summary per-bounce count {per_bounce:?}"
    );
    for (d, b) in frame.bounces.iter().enumerate() {
        let want = per_bounce.get(d).copied().unwrap_or(0);
        assert_eq!(want, b.counters.rays, "summary rays at bounce {d}");
    }
    assert_eq!(per_bounce.iter().sum::<u64>(), frame.rays, "summary rays");
    assert_eq!(shadow, frame.shadow_rays, "summary shadow rays");
    let mrays = summary_mrays(stdout);
    assert!(
        (mrays - frame.mrays_per_s).abs() <= 0.0051,
        "summary says {mrays} Mrays/s, the profile {}",
        frame.mrays_per_s
    );
}

/// Spans have non-negative times and are in start order.
fn check_spans(spans: &[Span], what: &str) {
    let mut previous = 0.0;
    for span in spans {
        assert!(
            span.start_ms >= 0.0,
            "{what} span starts before 0: {span:?}"
        );
        assert!(span.duration_ms >= 0.0, "{what}: {span:?}");
        assert!(
            span.start_ms >= previous,
            "{what} spans out of start order: {span:?}"
        );
        previous = span.start_ms;
    }
}

fn check_frame(frame: &Frame, settings: &Settings, expect: &Expect) {
    let pixels = u64::from(WIDTH * HEIGHT);
    let wave_log = &frame.wave_log;
    let dispatches = &frame.dispatches;
    let waves_traced = wave_log.len();

    // Dispatch count.
    let per_wave = dispatches_per_wave(MAX_DEPTH as u32) as usize;
    assert_eq!(frame.dispatch_count, dispatches.len());
    assert_eq!(
        dispatches.len(),
        waves_traced * per_wave + 2,
        "waves × dispatches per wave + accumulate_film (one pass of one tile) + resolve_film \
         dispatches"
    );

    // The wave log: indexes in order, batches of up to 32 waves, kept waves cover every pixel
    // exactly once.
    let mut kept = 0;
    let mut retraced = 0;
    let mut covered = vec![0u8; pixels as usize];
    let mut per_batch: BTreeMap<u32, u32> = BTreeMap::new();
    let mut last_batch = 0;
    for (i, w) in wave_log.iter().enumerate() {
        assert_eq!(w.index as usize, i, "wave_log in order");
        assert!(w.batch >= last_batch, "batches in order");
        last_batch = w.batch;
        *per_batch.entry(w.batch).or_default() += 1;
        assert!(ms(w.gpu_ms, "wave gpu_ms") >= 0.0);
        assert!(
            w.pixels >= 1 && w.pixels <= settings.wave_size,
            "wave pixels {w:?}"
        );
        if w.retraced {
            retraced += 1;
        } else {
            kept += 1;
            for p in w.first_pixel..w.first_pixel + w.pixels {
                covered[p as usize] += 1;
            }
        }
        check_wave_conservation(w, i);
    }
    assert!(
        covered.iter().all(|&c| c == 1),
        "the kept waves must cover every pixel exactly once"
    );
    assert!(
        per_batch.values().all(|&n| n <= 32),
        "a batch holds up to 32 waves"
    );
    assert_eq!(frame.waves, kept, "waves kept");
    assert_eq!(frame.retraced_waves, retraced, "retraced waves");
    if expect.wave_size.is_none() && expect.ray_capacity.is_none() {
        assert_eq!(waves_traced, 1, "a 64×48 image is one wave by default");
    }

    // Dispatches: recording order, wave/bounce/batch, times, queue traffic.
    let mut expected_stages = Vec::new();
    for w in 0..waves_traced as u32 {
        expected_stages.push((Stage::CameraRays, w, 0));
        for d in 0..=MAX_DEPTH as u32 {
            for stage in Stage::PER_BOUNCE {
                expected_stages.push((stage, w, d));
            }
        }
    }
    // The pass's accumulation is recorded under the last wave traced; the resolve covers the
    // tile.
    expected_stages.push((Stage::AccumulateFilm, waves_traced as u32 - 1, 0));
    expected_stages.push((Stage::ResolveFilm, 0, 0));
    let accumulate_batch = last_batch + 1;
    let resolve_batch = last_batch + 2;
    let mut previous_end = 0.0;
    let mut gpu_total = 0.0;
    let mut stage_counts: BTreeMap<Stage, (usize, f64)> = BTreeMap::new();
    let mut bounce_ms = [0.0; MAX_DEPTH + 1];
    let mut kept_closest = 0;
    let mut kept_shadow = 0;
    for (i, (d, want)) in dispatches.iter().zip(&expected_stages).enumerate() {
        let (stage, wave, bounce) = (d.stage, d.wave as usize, d.bounce as usize);
        assert_eq!(
            (d.stage, d.wave, d.bounce),
            *want,
            "dispatch {i} out of the documented recording order"
        );
        assert!(
            wave < waves_traced,
            "dispatch {i}: wave index not in wave_log"
        );
        let w = &wave_log[wave];
        if stage == Stage::ResolveFilm {
            assert_eq!(d.batch, resolve_batch, "the resolve is one batch more");
        } else if stage == Stage::AccumulateFilm {
            assert_eq!(
                d.batch, accumulate_batch,
                "the accumulation is a batch of its own"
            );
        } else {
            assert_eq!(d.batch, w.batch, "dispatch {i} in its wave's batch");
        }
        // Times: non-null on this device, non-negative, on one queue in order.
        let start = ms(d.gpu_start_ms, "gpu_start_ms");
        let time = ms(d.gpu_ms, "gpu_ms");
        assert!(start >= 0.0 && time >= 0.0, "dispatch {i}: {d:?}");
        if i == 0 {
            assert_eq!(
                start, 0.0,
                "gpu_start_ms is measured from the frame's first timestamp"
            );
        }
        assert!(
            start >= previous_end - 1e-6,
            "dispatch {i} starts before the previous one ends: {d:?}"
        );
        previous_end = start + time;
        gpu_total += time;
        let entry = stage_counts.entry(stage).or_default();
        entry.0 += 1;
        entry.1 += time;
        if !stage.outside_bounces() {
            bounce_ms[bounce] += time;
        }
        // Queue traffic, from the wave's counters.
        let c = &w.bounces[bounce];
        let next_rays = w.bounces.get(bounce + 1).map_or(0, |n| n.rays);
        let (items_in, items_out) = match stage {
            Stage::CameraRays => (u64::from(w.pixels), u64::from(w.pixels)),
            Stage::PrepareBounce | Stage::ClosestHit => (c.rays, c.rays),
            Stage::Shade => (c.rays, next_rays + c.shadow_rays),
            Stage::PrepareShadows => (c.shadow_rays, c.shadow_rays),
            Stage::ShadowTest => (c.shadow_rays, c.shadow_unoccluded),
            Stage::AccumulateFilm | Stage::ResolveFilm => (pixels, pixels),
            other => panic!("unexpected stage {other:?}"),
        };
        assert_eq!(
            (d.items_in, d.items_out),
            (items_in, items_out),
            "dispatch {i} items_in/items_out: {d:?}"
        );
        if time > 0.0 {
            let rate = d.mitems_per_s.expect("mitems_per_s with a time");
            assert!(
                close(rate, items_in as f64 / time / 1e3),
                "dispatch {i} mitems_per_s: {d:?}"
            );
        }
        if !w.retraced && stage == Stage::ClosestHit {
            kept_closest += items_in;
        }
        if !w.retraced && stage == Stage::ShadowTest {
            kept_shadow += items_in;
        }
    }

    // Frame totals.
    assert_eq!(
        kept_closest, frame.rays,
        "closest_hit items_in over kept waves = rays"
    );
    assert_eq!(
        kept_shadow, frame.shadow_rays,
        "shadow_test items_in over kept waves = shadow_rays"
    );
    assert_eq!(frame.dropped, 0);
    let gpu_ms = ms(frame.gpu_ms, "frame gpu_ms");
    assert!(
        close(gpu_ms, gpu_total),
        "gpu_ms is the sum of the dispatches'"
    );
    assert!(frame.wall_ms >= 0.0);
    assert!(
        gpu_ms <= frame.wall_ms + 1e-6,
        "GPU time inside the render call"
    );
    assert!(close(
        frame.mrays_per_s,
        (frame.rays + frame.shadow_rays) as f64 / gpu_ms / 1e3
    ));

    // Stages: the ones dispatched, with their counts and times.
    let got: Vec<Stage> = frame.stages.keys().copied().collect();
    let want: Vec<Stage> = stage_counts.keys().copied().collect();
    assert_eq!(got, want, "stages");
    let dispatched: BTreeSet<Stage> = expected_stages.iter().map(|s| s.0).collect();
    assert_eq!(got, dispatched.into_iter().collect::<Vec<_>>(), "stages");
    for (stage, total) in &frame.stages {
        let (n, time) = stage_counts[stage];
        assert_eq!(total.dispatches, n, "stages.{}.dispatches", name(*stage));
        assert!(
            close(ms(total.gpu_ms, "stage gpu_ms"), time),
            "stages.{}.gpu_ms",
            name(*stage)
        );
    }

    // Bounces: sums of the kept waves' counters.
    assert_eq!(frame.bounces.len(), MAX_DEPTH + 1, "bounces 0..=max_depth");
    for (d, b) in frame.bounces.iter().enumerate() {
        assert_eq!(b.bounce, d);
        assert!(
            close(ms(b.gpu_ms, "bounce gpu_ms"), bounce_ms[d]),
            "bounce {d} gpu_ms"
        );
        let mut sum = Counters::default();
        for w in wave_log.iter().filter(|w| !w.retraced) {
            sum.add(&w.bounces[d]);
        }
        assert_eq!(b.counters, sum, "bounce {d} = sum over kept waves");
    }
    let rays: u64 = frame.bounces.iter().map(|b| b.counters.rays).sum();
    assert_eq!(rays, frame.rays, "rays = sum over bounces");
    let shadow: u64 = frame.bounces.iter().map(|b| b.counters.shadow_rays).sum();
    assert_eq!(shadow, frame.shadow_rays);
    assert_eq!(
        frame.bounces[0].counters.rays, pixels,
        "one camera ray per pixel"
    );

    // Host spans of the frame.
    check_spans(&frame.host, "frame host");
    let names: Vec<&str> = frame.host.iter().map(|h| h.name.as_str()).collect();
    let mut want = Vec::new();
    for b in 0..=last_batch {
        want.push(format!("record batch {b}"));
        want.push(format!("submit and wait batch {b}"));
        want.push(format!("read statistics batch {b}"));
    }
    // One pass of one tile: its accumulation, then the tile's resolve, which also reads back
    // the film and any AOVs.
    want.push("accumulate film".to_string());
    want.push("resolve and readback".to_string());
    assert_eq!(names, want, "frame host spans");
    // The GPU's first timestamp lies within the first submission: read from the calibrated
    // device clock, or, without it, placed at the submission's start.
    let anchor = ms(frame.gpu_anchor_ms, "gpu_anchor_ms");
    let submit = &frame.host[1];
    let (submit_start, submit_ms) = (submit.start_ms, submit.duration_ms);
    match frame.gpu_clock {
        GpuClock::Calibrated => assert!(
            anchor >= submit_start - 0.05 && anchor <= submit_start + submit_ms,
            "calibrated gpu_anchor_ms {anchor} outside the first submission \
             [{submit_start}, {}]",
            submit_start + submit_ms
        ),
        GpuClock::FirstSubmission => assert!(
            close(anchor, submit_start),
            "gpu_anchor_ms is the first submission's start"
        ),
    }
}

/// The conservation equations of docs/profile-format.md for one wave.
fn check_wave_conservation(w: &Wave, i: usize) {
    let b = &w.bounces;
    assert_eq!(b.len(), MAX_DEPTH + 1, "wave {i}: one entry per bounce");
    for d in 0..=MAX_DEPTH {
        let c = &b[d];
        assert_eq!(
            c.rays,
            c.hits + c.misses,
            "wave {i} bounce {d}: rays = hits + misses"
        );
        let next = b.get(d + 1).map_or(0, |n| n.rays);
        assert_eq!(
            c.spawned,
            next + c.cut_depth + c.cut_contribution + c.dropped,
            "wave {i} bounce {d}: spawned = rays[d+1] + cut_depth + cut_contribution + dropped: \
             {c:?}"
        );
        assert!(
            c.shadow_rays <= LIGHTS * c.hits,
            "wave {i} bounce {d}: shadow_rays <= lights × hits"
        );
        assert!(
            c.shadow_unoccluded <= c.shadow_rays,
            "wave {i} bounce {d}: shadow_unoccluded <= shadow_rays"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 1. --profile

#[test]
fn profile_of_one_wave_is_complete_and_conserves_rays() {
    let listing = require_device!();
    let dir = TempDir::new("profile-one-wave");
    let scene = dir.write("scene.toml", SCENE);
    let out = dir.join("image.png");
    let profile = dir.join("profile.json");
    let run = render(&scene, &out, &["--profile", path_str(&profile)]);
    assert_eq!(png_file_size(&out), (WIDTH, HEIGHT));
    assert!(
        run.stdout
            .lines()
            .any(|l| l.starts_with("profile") && l.contains(path_str(&profile))),
        "the summary names the profile:\n{}",
        run.stdout
    );
    let p = read_profile(&profile);
    check_profile(
        &p,
        &run,
        &Expect {
            scene_path: &scene,
            ..Expect::default()
        },
        listing,
    );
    // The glass sphere spawns reflected and transmitted rays, so the ray tree is deep.
    let bounces = &p.frames[0].bounces;
    assert!(bounces[1].counters.rays > 0 && bounces[MAX_DEPTH].counters.rays > 0);
    assert!(bounces[0].counters.misses > 0, "the sky is visible");
}

#[test]
fn profile_of_many_waves_batches_and_frames() {
    let listing = require_device!();
    let dir = TempDir::new("profile-many-waves");
    let scene = dir.write("scene.toml", SCENE);
    let out = dir.join("image.png");
    let profile = dir.join("profile.json");
    // 3072 pixels in waves of 64: 48 waves, more than one batch of 32.
    let run = render(
        &scene,
        &out,
        &[
            "--profile",
            path_str(&profile),
            "--wave-size",
            "64",
            "--frames",
            "3",
        ],
    );
    let p = read_profile(&profile);
    check_profile(
        &p,
        &run,
        &Expect {
            scene_path: &scene,
            wave_size: Some(64),
            frames: 3,
            ..Expect::default()
        },
        listing,
    );
    let frame = &p.frames[0];
    assert_eq!(frame.wave_log.len(), 48);
    assert_eq!(frame.waves, 48);
    let batches: BTreeSet<u32> = frame.wave_log.iter().map(|w| w.batch).collect();
    assert_eq!(batches.into_iter().collect::<Vec<_>>(), [0, 1]);

    // A different wave size gives the same counters (--wave-size 1024: three waves).
    let profile2 = dir.join("profile2.json");
    let run2 = render(
        &scene,
        &dir.join("image2.png"),
        &["--profile", path_str(&profile2), "--wave-size", "1024"],
    );
    let p2 = read_profile(&profile2);
    check_profile(
        &p2,
        &run2,
        &Expect {
            scene_path: &scene,
            wave_size: Some(1024),
            ..Expect::default()
        },
        listing,
    );
    let frame2 = &p2.frames[0];
    assert_eq!(frame2.waves, 3);
    assert_eq!(bounce_counts(frame2), bounce_counts(frame));
    assert_same_bytes(&out, &[&dir.join("image2.png")]);
}

#[test]
fn profile_with_tiny_queues_logs_retraced_waves_and_keeps_the_image() {
    let listing = require_device!();
    let dir = TempDir::new("profile-retraced");
    let scene = dir.write("scene.toml", SCENE);
    let plain = dir.join("plain.png");
    render(&scene, &plain, &[]);
    let out = dir.join("image.png");
    let profile = dir.join("profile.json");
    // Waves of 48 pixels where 48 rays fit a queue: rows crossing both spheres overflow.
    let run = render(
        &scene,
        &out,
        &["--profile", path_str(&profile), "--ray-capacity", "48"],
    );
    let p = read_profile(&profile);
    check_profile(
        &p,
        &run,
        &Expect {
            scene_path: &scene,
            ray_capacity: Some(48),
            ..Expect::default()
        },
        listing,
    );
    let frame = &p.frames[0];
    assert!(
        frame.retraced_waves > 0,
        "expected retraced waves: {}",
        run.stdout
    );
    // A retraced wave's own counters show why: something was dropped.
    for w in frame.wave_log.iter().filter(|w| w.retraced) {
        assert!(
            w.bounces.iter().any(|b| b.dropped + b.shadow_dropped > 0),
            "retraced wave without drops: {w:?}"
        );
    }
    assert_same_bytes(&plain, &[&out]);
}

/// A tetrahedron (4 triangles) and a quad (one 4-gon: 2 triangles).
const TET_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
const QUAD_OBJ: &str = "v -3 -2 -1\nv 3 -2 -1\nv 3 2 -1\nv -3 2 -1\nf 1 2 3 4\n";

/// Two instances of the tetrahedron, one of the quad, a sphere and a lone triangle.
const MESH_SCENE: &str = r#"[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
width = 64
height = 48

[render]
max_depth = 3

[[lights]]
position = [5.0, 5.0, 5.0]

[[lights]]
position = [-5.0, 5.0, 5.0]

[materials.mirror]
reflectivity = 0.5

[[objects]]
type = "mesh"
path = "tet.obj"
translate = [-1.5, -0.5, 0.0]
material = "mirror"

[[objects]]
type = "sphere"
center = [0.0, 1.0, 0.0]
radius = 0.4

[[objects]]
type = "mesh"
path = "quad.obj"

[[objects]]
type = "triangle"
vertices = [[0.0, -1.0, 0.5], [0.5, -1.0, 0.5], [0.0, -0.5, 0.5]]

[[objects]]
type = "mesh"
path = "tet.obj"
translate = [1.0, -0.5, 0.0]
rotate = { axis = [0.0, 1.0, 0.0], degrees = 30.0 }
"#;

#[test]
fn profile_scene_statistics_count_meshes_once() {
    require_device!();
    let dir = TempDir::new("profile-meshes");
    dir.write("tet.obj", TET_OBJ);
    dir.write("quad.obj", QUAD_OBJ);
    let scene = dir.write("scene.toml", MESH_SCENE);
    let profile = dir.join("profile.json");
    // Through the grid at both levels, whose records this checks.
    let run = render(
        &scene,
        &dir.join("image.png"),
        &["--profile", path_str(&profile), "--accel", "grid"],
    );
    let p = read_profile(&profile);
    let sc = &p.scene;
    assert_eq!(
        (sc.accel.as_str(), sc.top_accel.kind.as_str()),
        ("grid", "grid")
    );
    let objects = &sc.objects;
    assert_eq!(
        (
            objects.spheres,
            objects.planes,
            objects.triangles,
            objects.mesh_instances
        ),
        (1, 0, 1, 3)
    );
    assert_eq!(sc.lights as u64, LIGHTS);
    assert_eq!(sc.mesh_triangles, 6, "each mesh counted once");
    // Grids: 8 bytes per cell range and 4 per reference (docs/BENCHMARKS.md).
    let check_grid = |g: &luch::profile::schema::Grid, primitives: usize| {
        let cells: u64 = g.resolution.iter().map(|&n| u64::from(n)).product();
        assert_eq!(g.cells, cells);
        assert!((g.empty_cells as u64) < cells);
        assert_eq!(g.primitives, primitives, "grid {g:?}");
        assert!(g.references >= primitives, "grid {g:?}");
        assert_eq!(g.bytes as u64, 8 * cells + 4 * g.references as u64);
        assert!(g.build_ms >= 0.0);
        g.bytes
    };
    // The top grid holds the sphere, the triangle and the three instances.
    let mut grid_bytes = check_grid(&sc.top_grid, 5);
    assert_eq!(sc.mesh_grids.len(), 2, "one grid per mesh file");
    grid_bytes += check_grid(&sc.mesh_grids[0], 4); // tet.obj, used first
    grid_bytes += check_grid(&sc.mesh_grids[1], 2); // quad.obj
    assert!(sc.geometry_bytes > grid_bytes);
    let total: u64 = sc.buffers.iter().map(|b| b.bytes).sum();
    assert!(total >= sc.geometry_bytes as u64);

    let frame = &p.frames[0];
    assert_eq!(
        frame.dispatch_count,
        frame.wave_log.len() * dispatches_per_wave(MAX_DEPTH as u32) as usize + 2
    );
    for (i, w) in frame.wave_log.iter().enumerate() {
        check_wave_conservation(w, i);
    }
    check_summary(frame, &run.stdout);
}

// ---------------------------------------------------------------------------------------------
// 2. --trace-events

/// The `args` of a GPU slice.
fn dispatch_args(e: &TraceEvent) -> &luch::profile::trace_schema::DispatchArgs {
    match &e.args {
        Some(EventArgs::Dispatch(a)) => a,
        other => panic!("GPU slice {:?} with args {other:?}", e.name),
    }
}

#[test]
fn trace_events_match_the_profile() {
    let listing = require_device!();
    let dir = TempDir::new("trace-events");
    let scene = dir.write("scene.toml", SCENE);
    let out = dir.join("image.png");
    let profile = dir.join("profile.json");
    let trace = dir.join("trace.json");
    let run = render(
        &scene,
        &out,
        &[
            "--profile",
            path_str(&profile),
            "--trace-events",
            path_str(&trace),
            "--wave-size",
            "1024",
            "--frames",
            "2",
        ],
    );
    assert!(
        run.stdout.lines().any(|l| l.contains(path_str(&trace))),
        "the summary names the trace:\n{}",
        run.stdout
    );
    let p = read_profile(&profile);
    check_profile(
        &p,
        &run,
        &Expect {
            scene_path: &scene,
            wave_size: Some(1024),
            frames: 2,
            ..Expect::default()
        },
        listing,
    );
    let (t, _) = read_as::<Trace>(&trace);
    assert_eq!(t.display_time_unit, "ms");
    assert!(t.other_data.generator.contains(env!("CARGO_PKG_VERSION")));
    let device_name = &p.device.name;
    assert_eq!(&t.other_data.device, device_name);
    let events = &t.trace_events;

    // Metadata names the process and both threads.
    let meta = |name: &str, tid: Option<u32>| -> String {
        let e = events
            .iter()
            .find(|e| e.ph == Phase::Metadata && e.name == name && e.tid == tid)
            .unwrap_or_else(|| panic!("no {name} metadata for tid {tid:?}"));
        assert_eq!(e.pid, 1);
        match &e.args {
            Some(EventArgs::TrackName(n)) => n.name.clone(),
            other => panic!("{name} metadata with args {other:?}"),
        }
    };
    assert_eq!(meta("process_name", None), "luch");
    assert_eq!(meta("thread_name", Some(1)), "host");
    assert_eq!(
        meta("thread_name", Some(2)),
        format!("GPU queue ({device_name})")
    );

    // GPU slices: one per dispatch of each frame, in order, at the anchored times.
    let slice_time = |e: &TraceEvent| {
        let (ts, dur) = (e.ts.expect("slice ts"), e.dur.expect("slice dur"));
        assert!(dur >= 0.0, "negative dur: {e:?}");
        (ts, dur)
    };
    let gpu: Vec<&TraceEvent> = events
        .iter()
        .filter(|e| e.cat == Some(Category::Gpu))
        .collect();
    let total: usize = p.frames.iter().map(|fr| fr.dispatch_count).sum();
    assert_eq!(gpu.len(), total, "one gpu event per dispatch");
    let mut gpu_iter = gpu.iter();
    for (fi, frame) in p.frames.iter().enumerate() {
        let anchor = ms(frame.gpu_anchor_ms, "gpu_anchor_ms");
        for d in &frame.dispatches {
            let e = gpu_iter.next().expect("a gpu event per dispatch");
            assert_eq!(e.ph, Phase::Complete);
            assert_eq!((e.pid, e.tid), (1, Some(2)));
            let args = dispatch_args(e);
            assert_eq!(args.frame, fi);
            assert_eq!(
                (args.stage, args.bounce, args.wave, args.batch),
                (d.stage, d.bounce, d.wave, d.batch),
                "args of {e:?}"
            );
            assert_eq!((args.items_in, args.items_out), (d.items_in, d.items_out));
            if Stage::PER_BOUNCE.contains(&args.stage) {
                assert_eq!(e.name, format!("{} bounce {}", name(d.stage), args.bounce));
            } else {
                assert_eq!(e.name, name(d.stage));
            }
            let (ts, dur) = slice_time(e);
            assert!(close(dur, ms(d.gpu_ms, "gpu_ms") * 1e3), "dur of {e:?}");
            assert!(
                close(ts, (anchor + ms(d.gpu_start_ms, "gpu_start_ms")) * 1e3),
                "ts of {e:?} is not gpu_anchor_ms + gpu_start_ms"
            );
        }
    }

    // Host slices: one per host span of the profile, on the host clock.
    let host: Vec<&TraceEvent> = events
        .iter()
        .filter(|e| e.cat == Some(Category::Host))
        .collect();
    let mut spans: Vec<&Span> = p.host.iter().collect();
    for frame in &p.frames {
        spans.extend(&frame.host);
    }
    assert_eq!(host.len(), spans.len(), "one host event per host span");
    for span in &spans {
        let e = host
            .iter()
            .find(|e| e.name == span.name && close(slice_time(e).0, span.start_ms * 1e3))
            .unwrap_or_else(|| panic!("no host event for span {span:?}"));
        assert_eq!(e.ph, Phase::Complete);
        assert_eq!((e.pid, e.tid), (1, Some(1)));
        assert!(close(slice_time(e).1, span.duration_ms * 1e3));
    }
    for name in [
        "scene load",
        "device open",
        "accel build",
        "upload",
        "pipelines",
    ] {
        assert!(
            host.iter().any(|e| e.name == name),
            "no host event {name:?}"
        );
    }

    // Counters: the ray queue at each closest_hit, the shadow queue at each shadow_test, and 0
    // at the end of each frame.
    for (counter, stage) in [
        ("ray queue", Stage::ClosestHit),
        ("shadow queue", Stage::ShadowTest),
    ] {
        let sizes: Vec<u64> = events
            .iter()
            .filter(|e| e.ph == Phase::Counter && e.name == counter)
            .map(|e| {
                assert!(e.ts.is_some_and(|ts| ts >= 0.0), "{e:?}");
                match &e.args {
                    Some(EventArgs::Counter(c)) => c.size,
                    other => panic!("counter {counter:?} with args {other:?}"),
                }
            })
            .collect();
        let mut want = Vec::new();
        for frame in &p.frames {
            want.extend(
                frame
                    .dispatches
                    .iter()
                    .filter(|d| d.stage == stage)
                    .map(|d| d.items_in),
            );
            want.push(0);
        }
        assert_eq!(sizes, want, "counter track {counter:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// 3. The beauty image does not change

#[test]
fn profiling_and_aovs_leave_the_image_bit_identical() {
    require_device!();
    let dir = TempDir::new("beauty");
    let scene = dir.write("scene.toml", SCENE);
    let plain = dir.join("plain.png");
    render(&scene, &plain, &[]);
    let out_dir = dir.sub("instrumented");
    let instrumented = out_dir.join("image.png");
    render(
        &scene,
        &instrumented,
        &[
            "--profile",
            path_str(&dir.join("p.json")),
            "--trace-events",
            path_str(&dir.join("t.json")),
            "--aov",
            "cells,tests,intervals,rays,shadow-rays,normal,depth,albedo",
            "--frames",
            "2",
        ],
    );
    assert_same_bytes(&plain, &[&instrumented]);
    // Also pixel by pixel, in case the encoder were to change.
    let a = image::open(&plain).expect("decode").to_rgba8();
    let b = image::open(&instrumented).expect("decode").to_rgba8();
    assert_eq!(a.dimensions(), (WIDTH, HEIGHT));
    assert!(a == b, "beauty pixels differ");
}

// ---------------------------------------------------------------------------------------------
// 4. --aov

#[test]
fn aovs_are_written_and_agree_with_the_profile() {
    require_device!();
    let dir = TempDir::new("aov");
    let scene = dir.write("scene.toml", SCENE);
    let out_dir = dir.sub("out");
    let out = out_dir.join("img.png");
    let profile = dir.join("profile.json");
    let run = render(
        &scene,
        &out,
        &[
            "--aov",
            "cells,tests,intervals",
            "--aov",
            "rays,shadow-rays,normal,depth,albedo",
            "--profile",
            path_str(&profile),
        ],
    );
    // Every AOV as PNG and EXR beside the image, and nothing else.
    let mut want = vec!["img.png".to_string()];
    for name in Aov::ALL.map(Aov::name) {
        want.push(format!("img.{name}.png"));
        want.push(format!("img.{name}.exr"));
    }
    want.sort();
    assert_eq!(entries(&out_dir), want);

    // One summary line per AOV; the scalar ones carry their range.
    let mut ranges: BTreeMap<&str, (f32, f32)> = BTreeMap::new();
    for aov in Aov::ALL {
        let name = aov.name();
        let png = out_dir.join(format!("img.{name}.png"));
        let exr = out_dir.join(format!("img.{name}.exr"));
        let lines: Vec<&str> = run
            .stdout
            .lines()
            .filter(|l| l.starts_with(&format!("aov {name} ")))
            .collect();
        assert_eq!(
            lines.len(),
            1,
            "one summary line for aov {name}:\n{}",
            run.stdout
        );
        let line = lines[0];
        assert!(
            line.contains(&format!("({}) |", aov.meaning())),
            "aov line {line:?}"
        );
        assert!(
            line.ends_with(&format!("| {} | {}", png.display(), exr.display())),
            "aov line {line:?}"
        );
        if aov.is_scalar() {
            let prefix = format!("aov {name} range ");
            assert!(line.starts_with(&prefix), "no range in {line:?}");
            let range = line[prefix.len()..].split(" (").next().unwrap();
            let (lo, hi) = range.split_once("..").expect("LO..HI");
            let lo: f32 = lo.parse().expect("range low");
            let hi: f32 = hi.parse().expect("range high");
            assert!(lo <= hi, "{line}");
            ranges.insert(name, (lo, hi));
        }
    }

    // Sizes: false-colour PNGs have a 24-pixel legend bar beneath, normal and albedo do not.
    for aov in Aov::ALL {
        let png = out_dir.join(format!("img.{}.png", aov.name()));
        let want = if aov.is_scalar() {
            (WIDTH, HEIGHT + 24)
        } else {
            (WIDTH, HEIGHT)
        };
        assert_eq!(png_file_size(&png), want, "size of {}", png.display());
    }

    let exr = |name: &str| -> Vec<[f32; 3]> {
        let path = out_dir.join(format!("img.{name}.exr"));
        let img = image::open(&path)
            .unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
            .to_rgb32f();
        assert_eq!(
            img.dimensions(),
            (WIDTH, HEIGHT),
            "size of {}",
            path.display()
        );
        img.pixels().map(|p| p.0).collect()
    };
    let p = read_profile(&profile);
    let frame = &p.frames[0];

    // Counts: integers, the same in all three channels, in the printed range.
    let mut counts: BTreeMap<&str, Vec<f32>> = BTreeMap::new();
    for name in ["cells", "tests", "intervals", "rays", "shadow-rays"] {
        let pixels = exr(name);
        let values: Vec<f32> = pixels
            .iter()
            .map(|p| {
                assert!(
                    p[0] == p[1] && p[1] == p[2],
                    "{name}: channels differ {p:?}"
                );
                assert!(
                    p[0] >= 0.0 && p[0].fract() == 0.0,
                    "{name}: not a count {p:?}"
                );
                p[0]
            })
            .collect();
        let lo = values.iter().cloned().fold(f32::INFINITY, f32::min);
        let hi = values.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        assert_eq!(
            (lo, hi),
            ranges[name],
            "{name}: the printed range is the EXR's"
        );
        counts.insert(name, values);
    }
    let rays = &counts["rays"];
    assert!(
        rays.iter().all(|&r| r >= 1.0),
        "every pixel traces its camera ray"
    );
    let sum = |v: &[f32]| v.iter().map(|&x| x as u64).sum::<u64>();
    assert_eq!(sum(rays), frame.rays, "rays EXR sums to the frame's rays");
    assert_eq!(
        sum(&counts["shadow-rays"]),
        frame.shadow_rays,
        "shadow-rays EXR sums to the frame's shadow_rays"
    );
    assert!(
        counts["tests"].iter().all(|&t| t >= 1.0),
        "every camera ray tests at least the plane"
    );
    // The profile's costs are the count AOVs' sums; the scene has no CSG to sweep.
    let costs = frame
        .costs
        .as_ref()
        .expect("a profile with --aov has costs");
    assert_eq!(
        costs.cells,
        sum(&counts["cells"]),
        "cells EXR sums to costs.cells"
    );
    assert_eq!(
        costs.tests,
        sum(&counts["tests"]),
        "tests EXR sums to costs.tests"
    );
    assert_eq!(
        costs.intervals,
        sum(&counts["intervals"]),
        "intervals EXR sums to costs.intervals"
    );
    assert_eq!((costs.intervals, costs.intervals_per_ray), (0, 0.0));
    assert!(costs.tests > 0 && costs.tests_per_ray > 0.0);

    // First-hit AOVs: depth is +inf exactly where albedo (and the normal) is 0.
    let depth = exr("depth");
    let albedo = exr("albedo");
    let normal = exr("normal");
    let mut missed = 0;
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for i in 0..depth.len() {
        let d = depth[i];
        assert!(d[0] == d[1] && d[1] == d[2], "depth channels differ {d:?}");
        let black = albedo[i] == [0.0; 3];
        if d[0] == f32::INFINITY {
            missed += 1;
            assert!(black, "pixel {i}: missed but albedo {:?}", albedo[i]);
            assert_eq!(normal[i], [0.0; 3], "pixel {i}: missed but a normal");
        } else {
            assert!(d[0] > 0.0 && d[0].is_finite(), "pixel {i}: depth {d:?}");
            assert!(!black, "pixel {i}: hit at depth {} with albedo 0", d[0]);
            let n = normal[i];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!(
                (len - 1.0).abs() < 1e-3,
                "pixel {i}: normal {n:?} is not unit"
            );
            lo = lo.min(d[0]);
            hi = hi.max(d[0]);
        }
    }
    assert!(
        missed > 0 && missed < depth.len(),
        "the sky and the scene are both visible"
    );
    assert_eq!(
        missed as u64, frame.bounces[0].counters.misses,
        "missed pixels = camera-ray misses"
    );
    assert_eq!((lo, hi), ranges["depth"], "depth range over the hit pixels");
}

#[test]
fn unknown_aov_is_a_one_line_error() {
    let dir = TempDir::new("aov-bogus");
    let scene = dir.write("scene.toml", SCENE);
    let out_dir = dir.sub("out");
    let out = out_dir.join("img.png");
    for aov in ["bogus", "rays,bogus"] {
        let run = luch([
            OsStr::new("render"),
            scene.as_os_str(),
            OsStr::new("-o"),
            out.as_os_str(),
            OsStr::new("--aov"),
            OsStr::new(aov),
            OsStr::new("--profile"),
            out_dir.join("p.json").as_os_str(),
        ]);
        let line = assert_failed_leaving_nothing(&run, &out_dir);
        assert_contains(&line, "bogus");
    }
}

// ---------------------------------------------------------------------------------------------
// 5. --workgroup-size

#[test]
fn workgroup_size_changes_no_pixel() {
    let listing = require_device!();
    let dir = TempDir::new("workgroup");
    let scene = dir.write("scene.toml", SCENE);
    let default = dir.join("default.png");
    render(&scene, &default, &[]);
    let w32 = dir.join("w32.png");
    let profile = dir.join("p32.json");
    let run = render(
        &scene,
        &w32,
        &["--workgroup-size", "32", "--profile", path_str(&profile)],
    );
    check_profile(
        &read_profile(&profile),
        &run,
        &Expect {
            scene_path: &scene,
            workgroup_size: 32,
            ..Expect::default()
        },
        listing,
    );
    let w128 = dir.join("w128.png");
    render(&scene, &w128, &["--workgroup-size", "128"]);
    assert_same_bytes(&default, &[&w32, &w128]);
}

#[test]
fn bad_workgroup_size_is_a_one_line_error() {
    require_device!();
    let dir = TempDir::new("workgroup-bad");
    let scene = dir.write("scene.toml", SCENE);
    let out_dir = dir.sub("out");
    let out = out_dir.join("img.png");
    for value in ["0", "100000", "-1", "x"] {
        let run = luch([
            OsStr::new("render"),
            scene.as_os_str(),
            OsStr::new("-o"),
            out.as_os_str(),
            OsStr::new("--workgroup-size"),
            OsStr::new(value),
            OsStr::new("--profile"),
            out_dir.join("p.json").as_os_str(),
        ]);
        let line = assert_failed_leaving_nothing(&run, &out_dir);
        assert_contains(&line, value);
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Bad paths and values

#[test]
fn profile_or_trace_into_a_missing_directory_is_a_one_line_error() {
    require_device!();
    let dir = TempDir::new("bad-paths");
    let scene = dir.write("scene.toml", SCENE);
    let out_dir = dir.sub("out");
    let out = out_dir.join("img.png");
    let missing = dir.join("missing");
    for flag in ["--profile", "--trace-events"] {
        let target = missing.join("x.json");
        let run = luch([
            OsStr::new("render"),
            scene.as_os_str(),
            OsStr::new("-o"),
            out.as_os_str(),
            OsStr::new(flag),
            target.as_os_str(),
            OsStr::new("--aov"),
            OsStr::new("rays"),
        ]);
        let line = assert_failed_leaving_nothing(&run, &out_dir);
        assert_contains(&line, path_str(&missing));
        assert!(
            !missing.exists(),
            "{flag}: the missing directory was created"
        );
    }
    // --frames 0 renders nothing.
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        out.as_os_str(),
        OsStr::new("--frames"),
        OsStr::new("0"),
    ]);
    assert_failed_leaving_nothing(&run, &out_dir);
}

#[test]
fn outputs_that_collide_or_are_directories_are_one_line_errors() {
    require_device!();
    let dir = TempDir::new("colliding-paths");
    let scene = dir.write("scene.toml", SCENE);
    let out_dir = dir.sub("out");
    let out = out_dir.join("img.png");
    let profile = out_dir.join("p.json");
    let existing_dir = out_dir.join("a-directory");
    let aov_png = out_dir.join("img.rays.png");
    let cases: [(&Path, &str); 4] = [
        (&out, "given twice"),
        (&profile, "given twice"),
        (&aov_png, "given twice"),
        (&existing_dir, "is a directory"),
    ];
    for (target, message) in cases {
        std::fs::create_dir_all(&existing_dir).expect("create directory");
        let run = luch([
            OsStr::new("render"),
            scene.as_os_str(),
            OsStr::new("-o"),
            out.as_os_str(),
            OsStr::new("--profile"),
            profile.as_os_str(),
            OsStr::new("--aov"),
            OsStr::new("rays"),
            OsStr::new("--trace-events"),
            target.as_os_str(),
        ]);
        std::fs::remove_dir(&existing_dir).expect("remove directory");
        let line = assert_failed_leaving_nothing(&run, &out_dir);
        assert_contains(&line, message);
    }
}

// ---------------------------------------------------------------------------------------------
// 7. luch bench --suite render

fn bench(args: &[&OsStr]) -> Run {
    let mut all = vec![OsStr::new("bench")];
    all.extend_from_slice(args);
    luch(all)
}

#[test]
fn bench_render_suite_sweeps_workgroup_size() {
    require_device!();
    let dir = TempDir::new("bench");
    let scenes = dir.sub("scenes");
    let scene_a = dir.write("scenes/alpha.toml", SCENE);
    dir.write("scenes/beta.toml", SCENE_B);
    let json = dir.join("bench.json");
    let run = bench(&[
        OsStr::new("--suite"),
        OsStr::new("render"),
        OsStr::new("--scenes"),
        scenes.as_os_str(),
        OsStr::new("--repeat"),
        OsStr::new("2"),
        OsStr::new("--sweep"),
        OsStr::new("workgroup-size=32,64"),
        OsStr::new("--json"),
        json.as_os_str(),
    ]);
    run.assert_ok();

    // Markdown: a table with a row per scene and setting, and the fastest-setting section.
    let table_rows: Vec<&str> = run
        .stdout
        .lines()
        .filter(|l| l.starts_with('|') && l.contains("workgroup-size="))
        .collect();
    for scene in ["alpha", "beta"] {
        for setting in ["workgroup-size=32", "workgroup-size=64"] {
            assert!(
                table_rows
                    .iter()
                    .any(|l| l.contains(scene) && l.contains(setting)),
                "no row for {scene} {setting}:\n{}",
                run.stdout
            );
        }
    }
    let fastest = run
        .stdout
        .find("Fastest setting per scene")
        .unwrap_or_else(|| panic!("no fastest-setting section:\n{}", run.stdout));
    let after = &run.stdout[fastest..];
    assert!(
        after.lines().any(|l| l.starts_with('|')),
        "no table after it"
    );
    for scene in ["alpha", "beta"] {
        assert!(
            after.lines().any(|l| l.starts_with(&format!("| {scene} "))),
            "no fastest setting for {scene}:\n{after}"
        );
    }

    // JSON.
    let (b, _) = read_as::<BenchJson>(&json);
    let BenchJson::Render(b) = b else {
        panic!("suite render wrote another suite's JSON");
    };
    assert_eq!(b.version, luch::bench::BENCH_VERSION);
    assert_eq!(b.repeat, 2);
    assert_eq!(b.runs.len(), 4, "one run per scene × setting");
    let mut rays: BTreeMap<String, Vec<(u64, u64)>> = BTreeMap::new();
    let mut settings: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for r in &b.runs {
        let scene = r.scene.clone();
        assert_eq!((r.width, r.height), (64, 48));
        let wg = r.setting.workgroup_size.expect("the swept workgroup size");
        settings.entry(scene.clone()).or_default().push(wg);
        let gpu = r
            .gpu_seconds
            .expect("gpu_seconds on a device with timestamps");
        for (key, m) in [
            ("mrays_per_second", r.mrays_per_second),
            ("gpu_seconds", gpu),
            ("wall_seconds", r.wall_seconds),
        ] {
            assert!(m.median > 0.0, "{key} median of {scene} wg {wg}");
            assert!(
                m.min <= m.median && m.median <= m.max,
                "{key}: min ≤ median ≤ max in {m:?}"
            );
        }
        rays.entry(scene).or_default().push((r.rays, r.shadow_rays));
    }
    for (scene, mut wgs) in settings {
        wgs.sort();
        assert_eq!(wgs, [32, 64], "{scene}: one run per setting");
    }
    for (scene, counts) in &rays {
        assert!(
            counts.windows(2).all(|w| w[0] == w[1]),
            "{scene}: rays differ between settings: {counts:?}"
        );
    }
    // The bench traces what `luch render` traces.
    let render_run = render(&scene_a, &dir.join("alpha.png"), &[]);
    let (per_bounce, shadow) = summary_counts(&render_run.stdout);
    assert_eq!(
        rays["alpha"][0],
        (per_bounce.iter().sum::<u64>(), shadow),
        "bench and render count the same rays"
    );
}

#[test]
fn bench_bad_input_is_a_one_line_error() {
    require_device!();
    let dir = TempDir::new("bench-bad");
    let scenes = dir.sub("scenes");
    dir.write("scenes/alpha.toml", SCENE);
    let out_dir = dir.sub("out");
    let json = out_dir.join("bench.json");
    let missing = dir.join("nonexistent");
    let cases: [(&[&str], &str); 7] = [
        (&["--sweep", "bogus=1"], "bogus"),
        (&["--sweep", "workgroup-size=0"], "workgroup-size=0"),
        (&["--sweep", "workgroup-size=a"], "workgroup-size=a"),
        (
            &["--sweep", "workgroup-size=32", "--sweep", "bogus=2"],
            "bogus",
        ),
        (&["--repeat", "0"], "0"),
        (&["--suite", "nope"], "nope"),
        (&["--scenes", path_str(&missing)], path_str(&missing)),
    ];
    for (extra, needle) in cases {
        let mut args: Vec<&OsStr> = vec![OsStr::new("--json"), json.as_os_str()];
        if !extra.contains(&"--scenes") {
            args.push(OsStr::new("--scenes"));
            args.push(scenes.as_os_str());
        }
        args.extend(extra.iter().map(OsStr::new));
        let run = bench(&args);
        let line = assert_failed_leaving_nothing(&run, &out_dir);
        assert_contains(&line, needle);
    }
    // A directory without scenes.
    let empty = dir.sub("empty");
    let run = bench(&[
        OsStr::new("--scenes"),
        empty.as_os_str(),
        OsStr::new("--json"),
        json.as_os_str(),
    ]);
    assert_failed_leaving_nothing(&run, &out_dir);
    assert!(dir.path().join("scenes/alpha.toml").exists());
}
