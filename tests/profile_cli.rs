//! End-to-end tests of the profiling instruments of `luch render` and of `luch bench --suite
//! render`, against docs/profile-format.md: `--profile` (structure, dispatch counts, times,
//! conservation of rays per wave and bounce, agreement with the summary line), `--trace-events`
//! (one GPU slice per dispatch, host slices, queue counters, thread names), `--aov` (files,
//! sizes, EXR contents against the profile), `--workgroup-size`, `--frames`, and that none of
//! them changes the beauty image.
//!
//! Bad input must give exactly one non-empty line on stderr starting with `error`, exit code 1,
//! and no output file.
//!
//! Tests that need a Vulkan device (lavapipe is enough) print a note and pass when there is
//! none, unless the environment variable `CI` is `true`, where they fail.

mod cli_support;

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::Path;

use luch::render::dispatches_per_wave;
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

fn read_json(path: &Path) -> Value {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("parse {}: {e}", path.display()))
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

// JSON accessors that fail with the key's name.

fn get<'a>(v: &'a Value, key: &str) -> &'a Value {
    v.get(key)
        .unwrap_or_else(|| panic!("missing key {key:?} in {}", short(v)))
}

fn u(v: &Value, key: &str) -> u64 {
    get(v, key)
        .as_u64()
        .unwrap_or_else(|| panic!("{key:?} is not an unsigned integer in {}", short(v)))
}

fn f(v: &Value, key: &str) -> f64 {
    get(v, key)
        .as_f64()
        .unwrap_or_else(|| panic!("{key:?} is not a number in {}", short(v)))
}

fn s<'a>(v: &'a Value, key: &str) -> &'a str {
    get(v, key)
        .as_str()
        .unwrap_or_else(|| panic!("{key:?} is not a string in {}", short(v)))
}

fn arr<'a>(v: &'a Value, key: &str) -> &'a Vec<Value> {
    get(v, key)
        .as_array()
        .unwrap_or_else(|| panic!("{key:?} is not an array in {}", short(v)))
}

fn short(v: &Value) -> String {
    let text = v.to_string();
    if text.len() > 400 {
        format!("{}…", &text[..400])
    } else {
        text
    }
}

fn assert_keys(v: &Value, keys: &[&str], what: &str) {
    let obj = v
        .as_object()
        .unwrap_or_else(|| panic!("{what} is not an object: {}", short(v)));
    for key in keys {
        assert!(obj.contains_key(*key), "{what} lacks {key:?}: {}", short(v));
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * (1.0 + a.abs().max(b.abs()))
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

const STAGES: [&str; 7] = [
    "camera_rays",
    "prepare_bounce",
    "closest_hit",
    "shade",
    "prepare_shadows",
    "shadow_test",
    "resolve_film",
];
const PER_BOUNCE: [&str; 5] = [
    "prepare_bounce",
    "closest_hit",
    "shade",
    "prepare_shadows",
    "shadow_test",
];
const COUNTERS: [&str; 10] = [
    "rays",
    "hits",
    "misses",
    "spawned",
    "cut_depth",
    "cut_contribution",
    "dropped",
    "shadow_rays",
    "shadow_unoccluded",
    "shadow_dropped",
];
const AOVS: [&str; 7] = [
    "cells",
    "tests",
    "rays",
    "shadow-rays",
    "normal",
    "depth",
    "albedo",
];
const SCALAR_AOVS: [&str; 5] = ["cells", "tests", "rays", "shadow-rays", "depth"];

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

// ---------------------------------------------------------------------------------------------
// The profile's checks, shared by the tests.

/// What a test expects of a profile.
struct Expect<'a> {
    scene_path: &'a Path,
    workgroup_size: u64,
    wave_size: Option<u64>,
    ray_capacity: Option<u64>,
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
fn check_profile(p: &Value, run: &Run, expect: &Expect, listing: &str) {
    // Top level, in the documented order.
    let top = [
        "format",
        "version",
        "luch_version",
        "device",
        "scene",
        "settings",
        "host",
        "frames",
    ];
    let keys: Vec<&str> = p
        .as_object()
        .expect("profile is an object")
        .keys()
        .map(|k| k.as_str())
        .filter(|k| top.contains(k))
        .collect();
    assert_eq!(keys, top, "top-level keys missing or out of order");
    assert_eq!(s(p, "format"), "luch-profile");
    assert_eq!(u(p, "version"), 1);
    assert_eq!(s(p, "luch_version"), env!("CARGO_PKG_VERSION"));

    // Device.
    let device = get(p, "device");
    assert_keys(
        device,
        &[
            "name",
            "type",
            "driver",
            "api_version",
            "subgroup_size",
            "timestamp_period_ns",
            "timestamp_valid_bits",
            "float_atomics",
            "limits",
        ],
        "device",
    );
    let name = s(device, "name");
    let chosen = listing
        .lines()
        .find(|l| l.starts_with('*'))
        .expect("chosen device");
    assert_contains(chosen, name);
    assert_contains(chosen, s(device, "driver"));
    assert_contains(chosen, s(device, "api_version"));
    // The doc lists discrete, integrated, virtual, cpu or other, "as `luch devices` prints
    // them"; `luch devices` prints "discrete GPU", …, "CPU". Accept either spelling.
    let kind = s(device, "type");
    let first_word = kind
        .split_whitespace()
        .next()
        .unwrap_or("")
        .to_ascii_lowercase();
    assert!(
        ["discrete", "integrated", "virtual", "cpu", "other"].contains(&first_word.as_str()),
        "device type {kind:?}"
    );
    assert_contains(chosen, &format!("{name} ({kind})"));
    assert!(
        run.stdout.starts_with(&format!("{name} | ")),
        "summary does not start with the device name {name:?}:\n{}",
        run.stdout
    );
    assert!(u(device, "subgroup_size") >= 1);
    assert!(get(device, "float_atomics").is_boolean());
    // Lavapipe (and every device this is tested on) has timestamps.
    assert!(
        f(device, "timestamp_period_ns") > 0.0,
        "timestamp_period_ns must be a positive number on this device"
    );
    assert!(u(device, "timestamp_valid_bits") > 0);
    let limits = get(device, "limits");
    for key in [
        "max_storage_buffer_range",
        "max_uniform_buffer_range",
        "max_push_constants_size",
        "max_compute_workgroup_invocations",
    ] {
        assert!(u(limits, key) > 0, "limits.{key}");
    }
    for key in ["max_compute_workgroup_count", "max_compute_workgroup_size"] {
        let xyz = arr(limits, key);
        assert_eq!(xyz.len(), 3, "limits.{key} has x, y, z");
        assert!(
            xyz.iter().all(|n| n.as_u64().unwrap_or(0) > 0),
            "limits.{key}"
        );
    }

    // Scene.
    let scene = get(p, "scene");
    assert_keys(
        scene,
        &[
            "path",
            "width",
            "height",
            "max_depth",
            "min_contribution",
            "objects",
            "lights",
            "mesh_triangles",
            "top_grid",
            "mesh_grids",
            "geometry_bytes",
            "buffers",
        ],
        "scene",
    );
    assert_eq!(s(scene, "path"), path_str(expect.scene_path));
    assert_eq!(u(scene, "width"), WIDTH as u64);
    assert_eq!(u(scene, "height"), HEIGHT as u64);
    assert_eq!(u(scene, "max_depth"), MAX_DEPTH as u64);
    assert_eq!(f(scene, "min_contribution"), 1.0 / 256.0);
    let objects = get(scene, "objects");
    assert_eq!(u(objects, "spheres"), 2);
    assert_eq!(u(objects, "planes"), 1);
    assert_eq!(u(objects, "triangles"), 0);
    assert_eq!(u(objects, "mesh_instances"), 0);
    assert_eq!(u(scene, "lights"), LIGHTS);
    assert_eq!(u(scene, "mesh_triangles"), 0);
    assert!(arr(scene, "mesh_grids").is_empty());
    let grid = get(scene, "top_grid");
    assert_keys(
        grid,
        &[
            "resolution",
            "cells",
            "empty_cells",
            "primitives",
            "references",
            "bytes",
            "build_ms",
        ],
        "top_grid",
    );
    let cells: u64 = arr(grid, "resolution")
        .iter()
        .map(|n| n.as_u64().expect("resolution"))
        .product();
    assert_eq!(u(grid, "cells"), cells, "cells = product of the resolution");
    assert!(u(grid, "empty_cells") <= cells);
    // The two spheres are offered to the grid (the plane is unbounded and may or may not be
    // counted as offered).
    assert!(u(grid, "primitives") >= 2);
    assert!(u(grid, "references") >= 2, "each sphere is in a cell");
    assert!(f(grid, "build_ms") >= 0.0);
    assert!(u(grid, "bytes") > 0);
    assert!(u(scene, "geometry_bytes") >= u(grid, "bytes"));
    let buffers = arr(scene, "buffers");
    assert!(!buffers.is_empty());
    let mut names = std::collections::BTreeSet::new();
    for b in buffers {
        assert!(!s(b, "name").is_empty());
        assert!(u(b, "bytes") > 0, "buffer {}", short(b));
        assert!(names.insert(s(b, "name")), "duplicate buffer {}", short(b));
    }

    // Settings.
    let settings = get(p, "settings");
    assert_keys(
        settings,
        &[
            "film",
            "grid_density",
            "workgroup_size",
            "wave_size",
            "ray_capacity",
            "shadow_capacity",
            "aov",
            "geometry_access",
            "addressed_arrays",
            "atomics",
        ],
        "settings",
    );
    // A small scene reads every geometry array through its descriptor binding.
    assert_eq!(s(settings, "geometry_access"), "auto");
    assert_eq!(s(settings, "atomics"), "ray");
    assert_eq!(arr(settings, "addressed_arrays").len(), 0);
    assert_eq!(s(settings, "film"), "FixedPoint");
    assert_eq!(f(settings, "grid_density"), 3.0);
    assert_eq!(u(settings, "workgroup_size"), expect.workgroup_size);
    let wave_size = u(settings, "wave_size");
    if let Some(w) = expect.wave_size {
        assert_eq!(wave_size, w);
    }
    if let Some(c) = expect.ray_capacity {
        assert_eq!(u(settings, "ray_capacity"), c);
    }
    assert!(wave_size >= 1 && wave_size <= u(settings, "ray_capacity"));
    assert!(u(settings, "shadow_capacity") >= 1);
    assert_eq!(get(settings, "aov").as_bool(), Some(!expect.aov.is_empty()));

    // Host spans outside the frames, in start order.
    let mut want_host: Vec<String> = [
        "scene load",
        "device open",
        "grid build",
        "upload",
        "pipelines",
        "write png",
    ]
    .iter()
    .map(|n| n.to_string())
    .collect();
    want_host.extend(expect.aov.iter().map(|a| format!("write aov {a}")));
    let host = arr(p, "host");
    let host_names: Vec<&str> = host.iter().map(|h| s(h, "name")).collect();
    assert_eq!(host_names, want_host, "host spans");
    check_spans(host, "host");

    // Frames.
    let frames = arr(p, "frames");
    assert_eq!(frames.len(), expect.frames, "one object per frame");
    for (i, frame) in frames.iter().enumerate() {
        assert_eq!(u(frame, "index"), i as u64);
        check_frame(frame, settings, expect);
    }
    let first = &frames[0];
    for frame in frames {
        for key in [
            "rays",
            "shadow_rays",
            "dropped",
            "waves",
            "retraced_waves",
            "dispatch_count",
        ] {
            assert_eq!(get(frame, key), get(first, key), "frames differ in {key}");
        }
        assert_eq!(
            strip_times(get(frame, "bounces")),
            strip_times(get(first, "bounces"))
        );
        assert_eq!(
            strip_times(get(frame, "wave_log")),
            strip_times(get(first, "wave_log"))
        );
    }

    // The summary line describes the last frame.
    check_summary(frames.last().unwrap(), &run.stdout);
}

/// The summary line's rays per bounce, shadow rays and Mrays/s are the frame's. It lists the
/// bounces up to the last one that traced a ray.
fn check_summary(frame: &Value, stdout: &str) {
    let (per_bounce, shadow) = summary_counts(stdout);
    let bounces = arr(frame, "bounces");
    assert!(
        !per_bounce.is_empty() && per_bounce.len() <= bounces.len(),
        "summary per-bounce count {per_bounce:?}"
    );
    for (d, b) in bounces.iter().enumerate() {
        let want = per_bounce.get(d).copied().unwrap_or(0);
        assert_eq!(want, u(b, "rays"), "summary rays at bounce {d}");
    }
    assert_eq!(
        per_bounce.iter().sum::<u64>(),
        u(frame, "rays"),
        "summary rays"
    );
    assert_eq!(shadow, u(frame, "shadow_rays"), "summary shadow rays");
    let mrays = summary_mrays(stdout);
    assert!(
        (mrays - f(frame, "mrays_per_s")).abs() <= 0.0051,
        "summary says {mrays} Mrays/s, the profile {}",
        f(frame, "mrays_per_s")
    );
}

/// Removes the timing fields, to compare counters across frames.
fn strip_times(v: &Value) -> Value {
    match v {
        Value::Object(map) => Value::Object(
            map.iter()
                .filter(|(k, _)| !k.ends_with("_ms"))
                .map(|(k, v)| (k.clone(), strip_times(v)))
                .collect(),
        ),
        Value::Array(items) => Value::Array(items.iter().map(strip_times).collect()),
        other => other.clone(),
    }
}

/// Spans are `{name, start_ms, duration_ms}` with non-negative times, in start order.
fn check_spans(spans: &[Value], what: &str) {
    let mut previous = 0.0;
    for span in spans {
        assert_keys(span, &["name", "start_ms", "duration_ms"], what);
        let start = f(span, "start_ms");
        assert!(start >= 0.0, "{what} span starts before 0: {}", short(span));
        assert!(f(span, "duration_ms") >= 0.0, "{what}: {}", short(span));
        assert!(
            start >= previous,
            "{what} spans out of start order: {}",
            short(span)
        );
        previous = start;
    }
}

fn check_frame(frame: &Value, settings: &Value, expect: &Expect) {
    assert_keys(
        frame,
        &[
            "index",
            "wall_ms",
            "gpu_ms",
            "gpu_anchor_ms",
            "gpu_clock",
            "rays",
            "shadow_rays",
            "dropped",
            "mrays_per_s",
            "waves",
            "retraced_waves",
            "dispatch_count",
            "stages",
            "bounces",
            "wave_log",
            "dispatches",
            "host",
        ],
        "frame",
    );
    let pixels = (WIDTH * HEIGHT) as u64;
    let wave_log = arr(frame, "wave_log");
    let dispatches = arr(frame, "dispatches");
    let waves_traced = wave_log.len();

    // Dispatch count.
    let per_wave = dispatches_per_wave(MAX_DEPTH as u32) as usize;
    assert_eq!(u(frame, "dispatch_count") as usize, dispatches.len());
    assert_eq!(
        dispatches.len(),
        waves_traced * per_wave + 1,
        "waves × dispatches per wave + 1 (resolve_film) dispatches"
    );

    // The wave log: indexes in order, batches of up to 32 waves, kept waves cover every pixel
    // exactly once.
    let mut kept = 0u64;
    let mut retraced = 0u64;
    let mut covered = vec![0u8; pixels as usize];
    let mut per_batch: BTreeMap<u64, u64> = BTreeMap::new();
    let mut last_batch = 0;
    for (i, w) in wave_log.iter().enumerate() {
        assert_keys(
            w,
            &[
                "index",
                "batch",
                "first_pixel",
                "pixels",
                "retraced",
                "gpu_ms",
                "bounces",
            ],
            "wave",
        );
        assert_eq!(u(w, "index"), i as u64, "wave_log in order");
        let batch = u(w, "batch");
        assert!(batch >= last_batch, "batches in order");
        last_batch = batch;
        *per_batch.entry(batch).or_default() += 1;
        assert!(f(w, "gpu_ms") >= 0.0);
        let n = u(w, "pixels");
        assert!(
            n >= 1 && n <= u(settings, "wave_size"),
            "wave pixels {}",
            short(w)
        );
        if get(w, "retraced").as_bool().expect("retraced is a bool") {
            retraced += 1;
        } else {
            kept += 1;
            let first = u(w, "first_pixel");
            for p in first..first + n {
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
    assert_eq!(u(frame, "waves"), kept, "waves kept");
    assert_eq!(u(frame, "retraced_waves"), retraced, "retraced waves");
    if expect.wave_size.is_none() && expect.ray_capacity.is_none() {
        assert_eq!(waves_traced, 1, "a 64×48 image is one wave by default");
    }

    // Dispatches: recording order, wave/bounce/batch, times, queue traffic.
    let mut expected_stages = Vec::new();
    for w in 0..waves_traced {
        expected_stages.push(("camera_rays", w, 0));
        for d in 0..=MAX_DEPTH {
            for stage in PER_BOUNCE {
                expected_stages.push((stage, w, d));
            }
        }
    }
    expected_stages.push(("resolve_film", 0, 0));
    let resolve_batch = last_batch + 1;
    let mut previous_end = 0.0;
    let mut gpu_total = 0.0;
    let mut stage_counts: BTreeMap<&str, (u64, f64)> = BTreeMap::new();
    let mut bounce_ms = [0.0; MAX_DEPTH + 1];
    let mut kept_closest = 0u64;
    let mut kept_shadow = 0u64;
    for (i, (d, want)) in dispatches.iter().zip(&expected_stages).enumerate() {
        assert_keys(
            d,
            &[
                "stage",
                "wave",
                "bounce",
                "batch",
                "gpu_start_ms",
                "gpu_ms",
                "items_in",
                "items_out",
                "mitems_per_s",
            ],
            "dispatch",
        );
        let stage = s(d, "stage");
        let wave = u(d, "wave") as usize;
        let bounce = u(d, "bounce") as usize;
        assert_eq!(
            (stage, wave, bounce),
            *want,
            "dispatch {i} out of the documented recording order"
        );
        assert!(
            wave < waves_traced,
            "dispatch {i}: wave index not in wave_log"
        );
        let w = &wave_log[wave];
        let batch = u(d, "batch");
        if stage == "resolve_film" {
            assert_eq!(batch, resolve_batch, "the resolve is one batch more");
        } else {
            assert_eq!(batch, u(w, "batch"), "dispatch {i} in its wave's batch");
        }
        // Times: non-null on this device, non-negative, on one queue in order.
        let start = f(d, "gpu_start_ms");
        let ms = f(d, "gpu_ms");
        assert!(start >= 0.0 && ms >= 0.0, "dispatch {i}: {}", short(d));
        if i == 0 {
            assert_eq!(
                start, 0.0,
                "gpu_start_ms is measured from the frame's first timestamp"
            );
        }
        assert!(
            start >= previous_end - 1e-6,
            "dispatch {i} starts before the previous one ends: {}",
            short(d)
        );
        previous_end = start + ms;
        gpu_total += ms;
        let entry = stage_counts.entry(stage).or_default();
        entry.0 += 1;
        entry.1 += ms;
        if stage != "camera_rays" && stage != "resolve_film" {
            bounce_ms[bounce] += ms;
        }
        // Queue traffic, from the wave's counters.
        let counters = arr(w, "bounces");
        let c = |key: &str| u(&counters[bounce], key);
        let next_rays = if bounce < MAX_DEPTH {
            u(&counters[bounce + 1], "rays")
        } else {
            0
        };
        let (items_in, items_out) = match stage {
            "camera_rays" => (u(w, "pixels"), u(w, "pixels")),
            "prepare_bounce" | "closest_hit" => (c("rays"), c("rays")),
            "shade" => (c("rays"), next_rays + c("shadow_rays")),
            "prepare_shadows" => (c("shadow_rays"), c("shadow_rays")),
            "shadow_test" => (c("shadow_rays"), c("shadow_unoccluded")),
            "resolve_film" => (pixels, pixels),
            other => panic!("unexpected stage {other}"),
        };
        assert_eq!(
            (u(d, "items_in"), u(d, "items_out")),
            (items_in, items_out),
            "dispatch {i} items_in/items_out: {}",
            short(d)
        );
        let rate = f(d, "mitems_per_s");
        if ms > 0.0 {
            assert!(
                close(rate, items_in as f64 / ms / 1e3),
                "dispatch {i} mitems_per_s: {}",
                short(d)
            );
        }
        let kept_wave = !get(w, "retraced").as_bool().unwrap();
        if kept_wave && stage == "closest_hit" {
            kept_closest += items_in;
        }
        if kept_wave && stage == "shadow_test" {
            kept_shadow += items_in;
        }
    }

    // Frame totals.
    let rays = u(frame, "rays");
    let shadow_rays = u(frame, "shadow_rays");
    assert_eq!(
        kept_closest, rays,
        "closest_hit items_in over kept waves = rays"
    );
    assert_eq!(
        kept_shadow, shadow_rays,
        "shadow_test items_in over kept waves = shadow_rays"
    );
    assert_eq!(u(frame, "dropped"), 0);
    let gpu_ms = f(frame, "gpu_ms");
    assert!(
        close(gpu_ms, gpu_total),
        "gpu_ms is the sum of the dispatches'"
    );
    assert!(f(frame, "wall_ms") >= 0.0);
    assert!(
        gpu_ms <= f(frame, "wall_ms") + 1e-6,
        "GPU time inside the render call"
    );
    assert!(close(
        f(frame, "mrays_per_s"),
        (rays + shadow_rays) as f64 / gpu_ms / 1e3
    ));

    // Stages.
    let stages = get(frame, "stages").as_object().expect("stages object");
    let stage_names: Vec<&str> = stages.keys().map(|k| k.as_str()).collect();
    let mut want_names: Vec<&str> = STAGES.to_vec();
    want_names.sort();
    let mut got_names = stage_names.clone();
    got_names.sort();
    assert_eq!(got_names, want_names, "stages");
    for (name, v) in stages {
        let (n, ms) = stage_counts[name.as_str()];
        assert_eq!(u(v, "dispatches"), n, "stages.{name}.dispatches");
        assert!(close(f(v, "gpu_ms"), ms), "stages.{name}.gpu_ms");
    }

    // Bounces: sums of the kept waves' counters.
    let bounces = arr(frame, "bounces");
    assert_eq!(bounces.len(), MAX_DEPTH + 1, "bounces 0..=max_depth");
    for (d, b) in bounces.iter().enumerate() {
        assert_eq!(u(b, "bounce"), d as u64);
        assert!(close(f(b, "gpu_ms"), bounce_ms[d]), "bounce {d} gpu_ms");
        for key in COUNTERS {
            let sum: u64 = wave_log
                .iter()
                .filter(|w| !get(w, "retraced").as_bool().unwrap())
                .map(|w| u(&arr(w, "bounces")[d], key))
                .sum();
            assert_eq!(u(b, key), sum, "bounce {d} {key} = sum over kept waves");
        }
    }
    assert_eq!(
        bounces.iter().map(|b| u(b, "rays")).sum::<u64>(),
        rays,
        "rays = sum over bounces"
    );
    assert_eq!(
        bounces.iter().map(|b| u(b, "shadow_rays")).sum::<u64>(),
        shadow_rays
    );
    assert_eq!(u(&bounces[0], "rays"), pixels, "one camera ray per pixel");

    // Host spans of the frame.
    let host = arr(frame, "host");
    check_spans(host, "frame host");
    let names: Vec<&str> = host.iter().map(|h| s(h, "name")).collect();
    let mut want = Vec::new();
    for b in 0..=last_batch {
        want.push(format!("record batch {b}"));
        want.push(format!("submit and wait batch {b}"));
        want.push(format!("read statistics batch {b}"));
    }
    want.push("resolve and readback".to_string());
    if !expect.aov.is_empty() {
        want.push("aov readback".to_string());
    }
    assert_eq!(names, want, "frame host spans");
    // The GPU's first timestamp lies within the first submission: read from the calibrated
    // device clock, or, without it, placed at the submission's start.
    let anchor = f(frame, "gpu_anchor_ms");
    let (submit_start, submit_ms) = (f(&host[1], "start_ms"), f(&host[1], "duration_ms"));
    match s(frame, "gpu_clock") {
        "calibrated" => assert!(
            anchor >= submit_start - 0.05 && anchor <= submit_start + submit_ms,
            "calibrated gpu_anchor_ms {anchor} outside the first submission \
             [{submit_start}, {}]",
            submit_start + submit_ms
        ),
        "first submission" => assert!(
            close(anchor, submit_start),
            "gpu_anchor_ms is the first submission's start"
        ),
        other => panic!("unknown gpu_clock {other:?}"),
    }
}

/// The conservation equations of docs/profile-format.md for one wave.
fn check_wave_conservation(w: &Value, i: usize) {
    let b = arr(w, "bounces");
    assert_eq!(b.len(), MAX_DEPTH + 1, "wave {i}: one entry per bounce");
    for d in 0..=MAX_DEPTH {
        let c = |key: &str| u(&b[d], key);
        for key in COUNTERS {
            c(key);
        }
        assert_eq!(
            c("rays"),
            c("hits") + c("misses"),
            "wave {i} bounce {d}: rays = hits + misses"
        );
        let next = if d < MAX_DEPTH {
            u(&b[d + 1], "rays")
        } else {
            0
        };
        assert_eq!(
            c("spawned"),
            next + c("cut_depth") + c("cut_contribution") + c("dropped"),
            "wave {i} bounce {d}: spawned = rays[d+1] + cut_depth + cut_contribution + dropped: {}",
            short(&b[d])
        );
        assert!(
            c("shadow_rays") <= LIGHTS * c("hits"),
            "wave {i} bounce {d}: shadow_rays <= lights × hits"
        );
        assert!(
            c("shadow_unoccluded") <= c("shadow_rays"),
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
    let p = read_json(&profile);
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
    let frame = &arr(&p, "frames")[0];
    let bounces = arr(frame, "bounces");
    assert!(u(&bounces[1], "rays") > 0 && u(&bounces[MAX_DEPTH], "rays") > 0);
    assert!(u(&bounces[0], "misses") > 0, "the sky is visible");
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
    let p = read_json(&profile);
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
    let frame = &arr(&p, "frames")[0];
    assert_eq!(arr(frame, "wave_log").len(), 48);
    assert_eq!(u(frame, "waves"), 48);
    let batches: std::collections::BTreeSet<u64> = arr(frame, "wave_log")
        .iter()
        .map(|w| u(w, "batch"))
        .collect();
    assert_eq!(batches.into_iter().collect::<Vec<_>>(), [0, 1]);

    // A different wave size gives the same counters (--wave-size 1024: three waves).
    let profile2 = dir.join("profile2.json");
    let run2 = render(
        &scene,
        &dir.join("image2.png"),
        &["--profile", path_str(&profile2), "--wave-size", "1024"],
    );
    let p2 = read_json(&profile2);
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
    let frame2 = &arr(&p2, "frames")[0];
    assert_eq!(u(frame2, "waves"), 3);
    assert_eq!(
        strip_times(get(frame2, "bounces")),
        strip_times(get(frame, "bounces"))
    );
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
    let p = read_json(&profile);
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
    let frame = &arr(&p, "frames")[0];
    let retraced = u(frame, "retraced_waves");
    assert!(retraced > 0, "expected retraced waves: {}", run.stdout);
    // A retraced wave's own counters show why: something was dropped.
    for w in arr(frame, "wave_log") {
        if get(w, "retraced").as_bool().unwrap() {
            assert!(
                arr(w, "bounces")
                    .iter()
                    .any(|b| u(b, "dropped") + u(b, "shadow_dropped") > 0),
                "retraced wave without drops: {}",
                short(w)
            );
        }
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
    let run = render(
        &scene,
        &dir.join("image.png"),
        &["--profile", path_str(&profile)],
    );
    let p = read_json(&profile);
    let sc = get(&p, "scene");
    let objects = get(sc, "objects");
    assert_eq!(u(objects, "spheres"), 1);
    assert_eq!(u(objects, "planes"), 0);
    assert_eq!(u(objects, "triangles"), 1);
    assert_eq!(u(objects, "mesh_instances"), 3);
    assert_eq!(u(sc, "lights"), LIGHTS);
    assert_eq!(u(sc, "mesh_triangles"), 6, "each mesh counted once");
    // Grids: 8 bytes per cell range and 4 per reference (docs/BENCHMARKS.md).
    let check_grid = |g: &Value, primitives: u64| {
        let cells: u64 = arr(g, "resolution")
            .iter()
            .map(|n| n.as_u64().unwrap())
            .product();
        assert_eq!(u(g, "cells"), cells);
        assert!(u(g, "empty_cells") < cells);
        assert_eq!(u(g, "primitives"), primitives, "grid {}", short(g));
        assert!(u(g, "references") >= primitives, "grid {}", short(g));
        assert_eq!(u(g, "bytes"), 8 * cells + 4 * u(g, "references"));
        assert!(f(g, "build_ms") >= 0.0);
        u(g, "bytes")
    };
    // The top grid holds the sphere, the triangle and the three instances.
    let mut grid_bytes = check_grid(get(sc, "top_grid"), 5);
    let mesh_grids = arr(sc, "mesh_grids");
    assert_eq!(mesh_grids.len(), 2, "one grid per mesh file");
    grid_bytes += check_grid(&mesh_grids[0], 4); // tet.obj, used first
    grid_bytes += check_grid(&mesh_grids[1], 2); // quad.obj
    assert!(u(sc, "geometry_bytes") > grid_bytes);
    let buffers = arr(sc, "buffers");
    let total: u64 = buffers.iter().map(|b| u(b, "bytes")).sum();
    assert!(total >= u(sc, "geometry_bytes"));

    let frame = &arr(&p, "frames")[0];
    let wave_log = arr(frame, "wave_log");
    assert_eq!(
        u(frame, "dispatch_count") as usize,
        wave_log.len() * dispatches_per_wave(MAX_DEPTH as u32) as usize + 1
    );
    for (i, w) in wave_log.iter().enumerate() {
        check_wave_conservation(w, i);
    }
    check_summary(frame, &run.stdout);
}

// ---------------------------------------------------------------------------------------------
// 2. --trace-events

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
    let p = read_json(&profile);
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
    let t = read_json(&trace);
    assert_eq!(s(&t, "displayTimeUnit"), "ms");
    let other = get(&t, "otherData");
    assert!(s(other, "generator").contains(env!("CARGO_PKG_VERSION")));
    let device_name = s(get(&p, "device"), "name");
    assert_eq!(s(other, "device"), device_name);
    let events = arr(&t, "traceEvents");

    // Metadata names the process and both threads.
    let meta = |name: &str, tid: Option<u64>| -> String {
        let e = events
            .iter()
            .find(|e| {
                e.get("ph").and_then(Value::as_str) == Some("M")
                    && e.get("name").and_then(Value::as_str) == Some(name)
                    && e.get("tid").and_then(Value::as_u64) == tid
            })
            .unwrap_or_else(|| panic!("no {name} metadata for tid {tid:?}"));
        assert_eq!(u(e, "pid"), 1);
        s(get(e, "args"), "name").to_string()
    };
    assert_eq!(meta("process_name", None), "luch");
    assert_eq!(meta("thread_name", Some(1)), "host");
    assert_eq!(
        meta("thread_name", Some(2)),
        format!("GPU queue ({device_name})")
    );

    let frames = arr(&p, "frames");
    // GPU slices: one per dispatch of each frame, in order, at the anchored times.
    let gpu: Vec<&Value> = events
        .iter()
        .filter(|e| e.get("cat").and_then(Value::as_str) == Some("gpu"))
        .collect();
    let total: u64 = frames.iter().map(|fr| u(fr, "dispatch_count")).sum();
    assert_eq!(gpu.len() as u64, total, "one gpu event per dispatch");
    let mut gpu_iter = gpu.iter();
    for (fi, frame) in frames.iter().enumerate() {
        let anchor = f(frame, "gpu_anchor_ms");
        for d in arr(frame, "dispatches") {
            let e = gpu_iter.next().unwrap();
            assert_eq!(s(e, "ph"), "X");
            assert_eq!((u(e, "pid"), u(e, "tid")), (1, 2));
            let args = get(e, "args");
            let stage = s(args, "stage");
            let name = s(e, "name");
            assert!(name.starts_with(stage), "event {name:?} for stage {stage}");
            assert_eq!(u(args, "frame"), fi as u64);
            for key in ["bounce", "wave", "batch", "items_in", "items_out"] {
                assert_eq!(get(args, key), get(d, key), "args.{key} of {}", short(e));
            }
            assert_eq!(stage, s(d, "stage"));
            let bounce = u(args, "bounce");
            if PER_BOUNCE.contains(&stage) {
                assert_eq!(name, format!("{stage} bounce {bounce}"));
            } else {
                assert_eq!(name, stage);
            }
            let dur = f(e, "dur");
            assert!(dur >= 0.0, "negative dur: {}", short(e));
            assert!(close(dur, f(d, "gpu_ms") * 1e3), "dur of {}", short(e));
            assert!(
                close(f(e, "ts"), (anchor + f(d, "gpu_start_ms")) * 1e3),
                "ts of {} is not gpu_anchor_ms + gpu_start_ms",
                short(e)
            );
        }
    }

    // Host slices: one per host span of the profile, on the host clock.
    let host: Vec<&Value> = events
        .iter()
        .filter(|e| e.get("cat").and_then(Value::as_str) == Some("host"))
        .collect();
    let mut spans: Vec<&Value> = arr(&p, "host").iter().collect();
    for frame in frames {
        spans.extend(arr(frame, "host"));
    }
    assert_eq!(host.len(), spans.len(), "one host event per host span");
    for span in &spans {
        let name = s(span, "name");
        let e = host
            .iter()
            .find(|e| s(e, "name") == name && close(f(e, "ts"), f(span, "start_ms") * 1e3))
            .unwrap_or_else(|| panic!("no host event for span {}", short(span)));
        assert_eq!(s(e, "ph"), "X");
        assert_eq!((u(e, "pid"), u(e, "tid")), (1, 1));
        assert!(f(e, "dur") >= 0.0);
        assert!(close(f(e, "dur"), f(span, "duration_ms") * 1e3));
    }
    for name in [
        "scene load",
        "device open",
        "grid build",
        "upload",
        "pipelines",
    ] {
        assert!(
            host.iter().any(|e| s(e, "name") == name),
            "no host event {name:?}"
        );
    }

    // Counters: the ray queue at each closest_hit, the shadow queue at each shadow_test, and 0
    // at the end of each frame.
    for (counter, stage) in [
        ("ray queue", "closest_hit"),
        ("shadow queue", "shadow_test"),
    ] {
        let sizes: Vec<u64> = events
            .iter()
            .filter(|e| {
                e.get("ph").and_then(Value::as_str) == Some("C")
                    && e.get("name").and_then(Value::as_str) == Some(counter)
            })
            .map(|e| {
                assert!(f(e, "ts") >= 0.0);
                u(get(e, "args"), "size")
            })
            .collect();
        let mut want = Vec::new();
        for frame in frames {
            want.extend(
                arr(frame, "dispatches")
                    .iter()
                    .filter(|d| s(d, "stage") == stage)
                    .map(|d| u(d, "items_in")),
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
            "cells,tests,rays,shadow-rays,normal,depth,albedo",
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
            "cells,tests",
            "--aov",
            "rays,shadow-rays,normal,depth,albedo",
            "--profile",
            path_str(&profile),
        ],
    );
    // Every AOV as PNG and EXR beside the image, and nothing else.
    let mut want = vec!["img.png".to_string()];
    for name in AOVS {
        want.push(format!("img.{name}.png"));
        want.push(format!("img.{name}.exr"));
    }
    want.sort();
    assert_eq!(entries(&out_dir), want);

    // One summary line per AOV; the scalar ones carry their range.
    let mut ranges: BTreeMap<&str, (f32, f32)> = BTreeMap::new();
    for name in AOVS {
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
            line.ends_with(&format!("| {} | {}", png.display(), exr.display())),
            "aov line {line:?}"
        );
        if SCALAR_AOVS.contains(&name) {
            let prefix = format!("aov {name} range ");
            assert!(line.starts_with(&prefix), "no range in {line:?}");
            let range = line[prefix.len()..].split(" | ").next().unwrap();
            let (lo, hi) = range.split_once("..").expect("LO..HI");
            let lo: f32 = lo.parse().expect("range low");
            let hi: f32 = hi.parse().expect("range high");
            assert!(lo <= hi, "{line}");
            ranges.insert(name, (lo, hi));
        }
    }

    // Sizes: false-colour PNGs have a 24-pixel legend bar beneath, normal and albedo do not.
    for name in AOVS {
        let png = out_dir.join(format!("img.{name}.png"));
        let want = if SCALAR_AOVS.contains(&name) {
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
    let p = read_json(&profile);
    let frame = &arr(&p, "frames")[0];

    // Counts: integers, the same in all three channels, in the printed range.
    let mut counts: BTreeMap<&str, Vec<f32>> = BTreeMap::new();
    for name in ["cells", "tests", "rays", "shadow-rays"] {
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
    assert_eq!(
        sum(rays),
        u(frame, "rays"),
        "rays EXR sums to the frame's rays"
    );
    assert_eq!(
        sum(&counts["shadow-rays"]),
        u(frame, "shadow_rays"),
        "shadow-rays EXR sums to the frame's shadow_rays"
    );
    assert!(
        counts["tests"].iter().all(|&t| t >= 1.0),
        "every camera ray tests at least the plane"
    );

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
        missed as u64,
        u(&arr(frame, "bounces")[0], "misses"),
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
        &read_json(&profile),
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
    let b = read_json(&json);
    assert_eq!(s(&b, "suite"), "render");
    assert_eq!(u(&b, "repeat"), 2);
    let runs = arr(&b, "runs");
    assert_eq!(runs.len(), 4, "one run per scene × setting");
    let mut rays: BTreeMap<String, Vec<(u64, u64)>> = BTreeMap::new();
    let mut settings: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    for r in runs {
        let scene = s(r, "scene").to_string();
        assert_eq!((u(r, "width"), u(r, "height")), (64, 48));
        let wg = u(get(r, "setting"), "workgroup_size");
        settings.entry(scene.clone()).or_default().push(wg);
        for key in ["mrays_per_second", "gpu_seconds", "wall_seconds"] {
            let m = get(r, key);
            let (lo, med, hi) = (f(m, "min"), f(m, "median"), f(m, "max"));
            assert!(med > 0.0, "{key} median of {scene} wg {wg}");
            assert!(
                lo <= med && med <= hi,
                "{key}: min ≤ median ≤ max in {}",
                short(m)
            );
        }
        rays.entry(scene)
            .or_default()
            .push((u(r, "rays"), u(r, "shadow_rays")));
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
