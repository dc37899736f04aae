//! End-to-end tests of progressive rendering on the command line: `--time-limit` stops after
//! the pass that crosses it, Ctrl-C (SIGINT) writes the passes done and exits with 130 (a second
//! one aborts and writes nothing), `-o x.exr` writes the linear film, and nothing but errors
//! reaches stderr when it is not a terminal.
//!
//! Tests that need a Vulkan device (lavapipe is enough) print a note and pass when there is
//! none, unless the environment variable `CI` is `true`, where they fail.

mod cli_support;
mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cli_support::{entries, luch, png_file_size, require_device, Run, TempDir};

/// A small scene with a light bright enough that the film exceeds 1 where the sphere faces it
/// (so the EXR's unclamped floats differ from the PNG's clamped ones).
const SCENE: &str = r#"background = [0.1, 0.2, 0.4]
ambient = [0.2, 0.2, 0.2]

[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 45.0
width = 64
height = 36

[render]
max_depth = 2

[[lights]]
position = [5.0, 5.0, 5.0]
color = [1.0, 1.0, 1.0]
intensity = 3.0

[materials.red]
color = [1.0, 0.3, 0.2]
ambient = 0.1
diffuse = 0.9

[[objects]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "red"
"#;

/// How long a killed render may take to write its image and exit.
const EXIT_TIMEOUT: Duration = Duration::from_secs(60);

/// `N` of "N of M passes" in `text`, with `M`.
fn passes_of(text: &str) -> Option<(u32, u32)> {
    let at = text.find(" passes")?;
    let before: Vec<&str> = text[..at].split_whitespace().rev().take(3).collect();
    match before[..] {
        [planned, "of", done] => Some((done.parse().ok()?, planned.parse().ok()?)),
        _ => None,
    }
}

/// Starts `luch ARGS` with stdout and stderr piped.
fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the luch binary")
}

/// Sends SIGINT to `child`.
fn interrupt(child: &Child) {
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(status.success(), "kill -INT failed");
}

/// Waits for `child` (killing it after [`EXIT_TIMEOUT`]) and collects what it printed.
fn finish(mut child: Child) -> Run {
    let started = Instant::now();
    while child.try_wait().expect("wait for luch").is_none() {
        if started.elapsed() > EXIT_TIMEOUT {
            let _ = child.kill();
            panic!("luch did not exit within {EXIT_TIMEOUT:?} of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let output = child.wait_with_output().expect("collect luch's output");
    Run {
        code: output.status.code(),
        stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
    }
}

/// Decodes the PNG at `path` and checks its size.
fn assert_valid_png(path: &Path, width: u32, height: u32, run: &Run) {
    assert_eq!(png_file_size(path), (width, height), "{}", run.describe());
    let decoded = image::open(path).unwrap_or_else(|e| {
        panic!(
            "{} does not decode: {e}\n{}",
            path.display(),
            run.describe()
        )
    });
    assert_eq!((decoded.width(), decoded.height()), (width, height));
}

#[test]
fn time_limit_stops_after_the_pass_that_crosses_it() {
    require_device!();
    let tmp = TempDir::new("time_limit");
    let scene = tmp.write("scene.toml", SCENE);
    let out = tmp.out_dir();
    let image = out.join("image.png");
    let args = [
        "render",
        scene.to_str().unwrap(),
        "-o",
        image.to_str().unwrap(),
        "--samples",
        "8",
        "--time-limit",
        "0.001",
    ];
    let run = luch(args);
    run.assert_ok();
    let ctx = run.describe();
    let lines = run.stdout_lines();
    assert_eq!(lines.len(), 1, "one summary line:\n{ctx}");
    let (done, planned) = passes_of(lines[0]).unwrap_or_else(|| panic!("no N of M passes:\n{ctx}"));
    assert_eq!(planned, 64, "{ctx}");
    // Every pass takes far longer than 1 ms, so the first one crosses the limit.
    assert_eq!(done, 1, "{ctx}");
    assert!(
        lines[0].ends_with("1 of 64 passes: 1 sample per pixel, stopped at the time limit"),
        "{ctx}"
    );
    assert!(run.stderr.is_empty(), "{ctx}");
    assert_valid_png(&image, 64, 36, &run);
    assert_eq!(entries(&out), ["image.png"], "{ctx}");
}

#[test]
fn a_time_limit_not_reached_renders_every_pass() {
    require_device!();
    let tmp = TempDir::new("time_limit_not_reached");
    let scene = tmp.write("scene.toml", SCENE);
    let image = tmp.out_dir().join("image.png");
    let run = luch([
        "render",
        scene.to_str().unwrap(),
        "-o",
        image.to_str().unwrap(),
        "--samples",
        "2",
        "--time-limit",
        "3600",
    ]);
    run.assert_ok();
    let lines = run.stdout_lines();
    assert_eq!(lines.len(), 1, "{}", run.describe());
    assert!(
        lines[0].ends_with("| 4 samples per pixel"),
        "{}",
        run.describe()
    );
    assert_valid_png(&image, 64, 36, &run);
}

#[test]
fn sigint_writes_the_passes_done_and_exits_130() {
    require_device!();
    let tmp = TempDir::new("sigint");
    let scene = tmp.write("scene.toml", SCENE);
    let out = tmp.out_dir();
    let image = out.join("image.png");
    // 1024 passes at 320×180: about 20 s on lavapipe (2 cores), so the signal lands
    // long before the end.
    let child = spawn(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        image.to_str().unwrap(),
        "--samples",
        "32",
        "--width",
        "320",
        "--height",
        "180",
    ]);
    // The handler is installed before any setup, and a Ctrl-C before the first pass still
    // ends with one pass, so the exact moment does not matter.
    std::thread::sleep(Duration::from_millis(1500));
    interrupt(&child);
    let run = finish(child);
    let ctx = run.describe();
    assert_eq!(run.code, Some(130), "{ctx}");
    assert!(!run.stderr.contains("panicked"), "{ctx}");
    let line = run
        .stderr_lines()
        .into_iter()
        .find(|l| l.starts_with("interrupted after"))
        .unwrap_or_else(|| panic!("no `interrupted after` line:\n{ctx}"))
        .to_owned();
    let (done, planned) = passes_of(&line).unwrap_or_else(|| panic!("no N of M passes:\n{ctx}"));
    assert_eq!(planned, 1024, "{ctx}");
    assert!((1..planned).contains(&done), "{ctx}");
    let spp = if done == 1 {
        "1 sample per pixel".to_string()
    } else {
        format!("{done} samples per pixel")
    };
    assert_eq!(
        line,
        format!("interrupted after {done} of 1024 passes: {spp}"),
        "{ctx}"
    );
    // The summary on stdout says the same.
    assert!(
        run.stdout
            .contains(&format!("{done} of 1024 passes: {spp}, interrupted")),
        "{ctx}"
    );
    assert_valid_png(&image, 320, 180, &run);
    assert_eq!(entries(&out), ["image.png"], "no temporary file:\n{ctx}");
}

#[test]
fn a_second_sigint_aborts_without_output() {
    require_device!();
    let tmp = TempDir::new("sigint_twice");
    let scene = tmp.write("scene.toml", SCENE);
    let out = tmp.out_dir();
    let image = out.join("image.png");
    // A large image, so that the first pass outlasts the gap between the two signals by far:
    // the second must come while the pass the first one let finish is still being traced. A
    // pass of this scene takes about 60 ms at 640×360 on lavapipe (2 cores), 1.5 s at this
    // size, against a gap of 20 ms.
    let child = spawn(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        image.to_str().unwrap(),
        "--samples",
        "32",
        "--width",
        "3840",
        "--height",
        "2160",
    ]);
    std::thread::sleep(Duration::from_millis(500));
    interrupt(&child);
    std::thread::sleep(Duration::from_millis(20));
    interrupt(&child);
    let run = finish(child);
    let ctx = run.describe();
    assert_eq!(run.code, Some(130), "{ctx}");
    assert!(run.stdout.is_empty(), "{ctx}");
    assert!(!run.stderr.contains("interrupted after"), "{ctx}");
    assert_eq!(
        entries(&out),
        Vec::<String>::new(),
        "nothing written:\n{ctx}"
    );
}

/// sRGB encoding (IEC 61966-2-1) of a linear value, as the resolve kernel does it, in 8 bits.
fn srgb8(linear: f32) -> f32 {
    let c = linear.clamp(0.0, 1.0);
    let encoded = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    encoded * 255.0
}

#[test]
fn exr_output_holds_the_linear_film() {
    require_device!();
    let tmp = TempDir::new("exr");
    let scene = tmp.write("scene.toml", SCENE);
    let out = tmp.out_dir();
    let mut runs = Vec::new();
    for name in ["image.exr", "image.png"] {
        let path = out.join(name);
        let run = luch([
            "render",
            scene.to_str().unwrap(),
            "-o",
            path.to_str().unwrap(),
            "--samples",
            "2",
        ]);
        run.assert_ok();
        assert!(run.stderr.is_empty(), "{}", run.describe());
        runs.push(run);
    }
    assert_eq!(entries(&out), ["image.exr", "image.png"]);
    let exr = image::open(out.join("image.exr"))
        .expect("decode the EXR")
        .to_rgb32f();
    let png = image::open(out.join("image.png"))
        .expect("decode the PNG")
        .to_rgb8();
    assert_eq!(exr.dimensions(), (64, 36));
    assert_eq!(png.dimensions(), (64, 36));

    // The PNG is the film clamped and sRGB-encoded; within one step for the GPU's pow
    // (lavapipe: every channel within 0.5 + 1e-3 of the CPU's encoding).
    let worst = exr
        .pixels()
        .zip(png.pixels())
        .flat_map(|(e, p)| (0..3).map(move |c| (srgb8(e[c]) - p[c] as f32).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst <= 1.0, "EXR and PNG differ by {worst} 8-bit steps");
    // Unclamped: the lit side of the sphere is brighter than 1.
    let brightest = exr.pixels().flat_map(|p| p.0).fold(0.0f32, f32::max);
    assert!(brightest > 1.0, "brightest EXR value {brightest}: clamped?");

    // Exactly the library's film for the same scene and settings (the fixed-point film adds
    // in any order to the same bits).
    let Some(context) = common::context() else {
        return;
    };
    let mut scene = common::scene(SCENE);
    scene.render.sampling.samples = 2;
    let frame = common::render(&context, &scene, luch::render::RenderOptions::default());
    assert_eq!((frame.passes, frame.passes_planned), (4, 4));
    let film: Vec<[f32; 3]> = exr.pixels().map(|p| p.0).collect();
    assert!(
        film == frame.film,
        "the EXR's pixels are not the library's Frame::film"
    );
    let rgb: Vec<u8> = frame
        .rgba8
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    assert!(
        rgb == png.into_raw(),
        "the PNG's pixels are not the library's Frame::rgba8"
    );
}

#[test]
fn no_progress_on_stderr_when_it_is_not_a_terminal() {
    require_device!();
    let tmp = TempDir::new("no_progress");
    let scene = tmp.write("scene.toml", SCENE);
    let image = tmp.out_dir().join("image.png");
    let args = [
        "render",
        scene.to_str().unwrap(),
        "-o",
        image.to_str().unwrap(),
        "--samples",
        "4",
        "--frames",
        "2",
    ];
    let run = luch(args);
    run.assert_ok();
    assert!(
        run.stderr.is_empty(),
        "stderr not empty:\n{}",
        run.describe()
    );
    let lines = run.stdout_lines();
    assert_eq!(lines.len(), 1, "{}", run.describe());
    assert!(
        lines[0].ends_with("| 16 samples per pixel"),
        "{}",
        run.describe()
    );

    // --quiet: nothing on either stream, and the image all the same.
    std::fs::remove_file(&image).unwrap();
    let run = luch(args.iter().copied().chain(["--quiet"]));
    run.assert_ok();
    assert!(
        run.stdout.is_empty() && run.stderr.is_empty(),
        "{}",
        run.describe()
    );
    assert_valid_png(&image, 64, 36, &run);
}
