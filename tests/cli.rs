//! End-to-end tests of the `luch` command line.
//!
//! Bad input (scene files, command-line values, device selection, output paths) is one table,
//! [`BAD_INPUT`], run by [`bad_input_fails_cleanly`]: every row must exit with code 1 and print
//! exactly one non-empty line on stderr, starting with `error` and holding the row's fragment
//! exactly once, without a panic, and must leave the files it was given as they were (no output
//! image, no temporary file). The scene reader's messages are unit-tested in
//! `src/scene/file/tests.rs`; the few scene rows here show that they reach the command line as
//! `path:line:col: message`. Good input must render a PNG of the right size and print one
//! summary line.
//!
//! Tests that need a Vulkan device (lavapipe is enough) print a note and pass when there is
//! none, unless the environment variable `CI` is `true`, where they fail.

mod cli_support;

use std::ffi::OsStr;
use std::path::Path;

use cli_support::{
    assert_contains, assert_error_line, devices_listing, entries, luch, png_size, require_device,
    Run, TempDir,
};

// ---------------------------------------------------------------------------------------------
// Helpers

/// Asserts the failure contract for a render, including that `output` was not written and that
/// `out_dir` (the directory `output` is in) holds exactly `expected_entries` afterwards.
fn assert_render_failed(
    run: &Run,
    output: &Path,
    out_dir: &Path,
    expected_entries: &[&str],
) -> String {
    let line = assert_error_line(run);
    assert!(
        !output.exists(),
        "{} exists after a failed render:\n{}",
        output.display(),
        run.describe()
    );
    assert_eq!(
        entries(out_dir),
        expected_entries,
        "unexpected files left in {} after a failed render:\n{}",
        out_dir.display(),
        run.describe()
    );
    line
}

/// A tiny valid scene: one red sphere in front of the camera, one white light, black sky.
const TINY_SCENE: &str = r#"# A tiny test scene.
background = [0.0, 0.0, 0.0]
ambient = [0.2, 0.2, 0.2]

[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 45.0
width = 32
height = 24

[render]
max_depth = 3

[[lights]]
position = [5.0, 5.0, 5.0]
color = [1.0, 1.0, 1.0]
intensity = 1.0

[materials.red]
color = [1.0, 0.0, 0.0]
ambient = 0.1
diffuse = 0.9

[[objects]]
type = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "red"
"#;

/// The same scene without a size, so it defaults to 640x480: only for CLI overrides.
fn tiny_scene_without_size() -> String {
    TINY_SCENE
        .lines()
        .filter(|l| !l.starts_with("width") && !l.starts_with("height"))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// The chosen (`*`) device's index, name and maxStorageBufferRange in MiB.
fn chosen_device(listing: &str) -> (usize, String, u64) {
    let mut lines = listing.lines();
    let first = lines
        .by_ref()
        .find(|l| l.starts_with('*'))
        .expect("a device marked with *");
    // "* 0: NAME (TYPE), driver ..., Vulkan ..."
    let rest = first[1..].trim_start();
    let (index, rest) = rest.split_once(':').expect("index: name");
    let index = index.trim().parse().expect("device index");
    let rest = rest.trim_start();
    let name = match rest.find(", driver") {
        Some(end) => {
            // Drop the trailing " (TYPE)".
            let with_type = &rest[..end];
            match with_type.rfind(" (") {
                Some(i) => with_type[..i].to_owned(),
                None => with_type.to_owned(),
            }
        }
        None => rest.to_owned(),
    };
    let details = lines.next().unwrap_or("");
    let range_mib = details
        .split("maxStorageBufferRange ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or(u64::MAX);
    (index, name, range_mib)
}

// ---------------------------------------------------------------------------------------------
// Bad input: one table

/// What is at the scene path `{scene}` before a run.
#[derive(Clone, Copy)]
enum Input {
    Text(&'static str),
    Bytes(&'static [u8]),
    Nothing,
    Directory,
}

/// What is at the output path `{out}` before a run; it must be the same afterwards.
#[derive(Clone, Copy)]
enum Before {
    /// Nothing, in an empty directory `{dir}`.
    Nothing,
    /// An older image ([`OLD_IMAGE`]).
    Image,
    /// An empty directory.
    Directory,
    /// Not even the directory `{dir}`.
    NoDirectory,
}

/// The bytes of the "older image" of [`Before::Image`].
const OLD_IMAGE: &[u8] = b"previous image";

/// One bad input and what its error line must say.
#[derive(Clone, Copy)]
struct Case {
    /// The arguments, split at whitespace; `{scene}`, `{out}` and `{dir}` stand for the paths
    /// of the scene file, of the output image and of the directory it is (to be) in.
    args: &'static str,
    /// More arguments after `args`.
    extra: &'static str,
    /// Must occur exactly once in the error line (with the placeholders of `args`).
    fragment: &'static str,
    /// Whether the error line must be `error: FRAGMENT` and nothing more.
    whole: bool,
    scene: Input,
    /// The file name of `{out}` in `{dir}`.
    output: &'static str,
    before: Before,
    /// The line of the scene the error must name, as `{scene}:LINE:COL: `.
    line: Option<usize>,
    /// Whether the row needs a Vulkan device.
    device: bool,
}

/// `luch render {scene} -o {out} EXTRA` on [`TINY_SCENE`].
const fn render(extra: &'static str, fragment: &'static str) -> Case {
    Case {
        args: "render {scene} -o {out}",
        extra,
        fragment,
        scene: Input::Text(TINY_SCENE),
        output: "image.png",
        before: Before::Nothing,
        line: None,
        whole: false,
        device: false,
    }
}

/// `luch ARGS`, with [`TINY_SCENE`] at `{scene}`.
const fn command(args: &'static str, fragment: &'static str) -> Case {
    Case {
        args,
        extra: "",
        ..render("", fragment)
    }
}

/// `luch render {scene} -o {out}` on `text`, which must fail at `line`.
const fn scene_at(text: &'static str, line: usize, fragment: &'static str) -> Case {
    Case {
        scene: Input::Text(text),
        line: Some(line),
        ..render("", fragment)
    }
}

impl Case {
    const fn input(self, scene: Input) -> Case {
        Case { scene, ..self }
    }

    const fn output(self, output: &'static str, before: Before) -> Case {
        Case {
            output,
            before,
            ..self
        }
    }

    const fn whole(self) -> Case {
        Case {
            whole: true,
            ..self
        }
    }

    const fn device(self) -> Case {
        Case {
            device: true,
            ..self
        }
    }
}

/// A camera that sees the origin, on lines 1 to 3, followed by `$rest` from line 4 on.
macro_rules! camera_and {
    ($rest:literal) => {
        concat!(
            "[camera]\nposition = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 0.0]\n",
            $rest
        )
    };
}

const BAD_INPUT: &[Case] = &[
    // The scene file. The I/O reason is given once, not once per level of the error chain.
    render("", "{scene}: No such file or directory (os error 2)")
        .input(Input::Nothing)
        .whole(),
    render("", "{scene}: Is a directory (os error 21)")
        .input(Input::Directory)
        .whole(),
    render("", "{scene}: stream did not contain valid UTF-8")
        .input(Input::Bytes(b"\xff\xfe[camera]\n"))
        .whole(),
    // A few of the scene reader's messages (all of them: src/scene/file/tests.rs).
    scene_at(camera_and!("fov = = 45.0\n"), 4, "invalid TOML"),
    scene_at(
        camera_and!("\n[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradiu = 1.0\n"),
        8,
        "objects[0].radiu: unknown field",
    ),
    scene_at(
        camera_and!(
            "\n[materials.red]\n\n[[objects]]\ntype = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\n\
             radius = 1.0\nmaterial = \"gold\"\n"
        ),
        11,
        "objects[0].material: unknown material \"gold\" (defined: red)",
    ),
    scene_at(
        "[camera]\nposition = [0.0, inf, 5.0]\nlook_at = [0.0, 0.0, 0.0]\n",
        2,
        "camera.position[1]: must be a finite number, got inf",
    ),
    scene_at(
        camera_and!("\n[render]\nmax_depth = 99\n"),
        6,
        "render.max_depth: must be <= 16, got 99",
    ),
    scene_at(
        "background = [0.0, 0.0, 0.0]\n",
        1,
        "camera: required table is missing",
    ),
    // A failed render leaves an image already at the output path as it was.
    scene_at(
        "[camera]\nposition = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 5.0]\n",
        3,
        "camera.look_at: equals camera.position",
    )
    .output("image.png", Before::Image),
    // Command-line values.
    render("--width 0", "'0' for '--width"),
    render("--height 0", "'0' for '--height"),
    render("--width abc", "'abc' for '--width"),
    render("--width=-5", "'-5' for '--width"),
    render("--max-depth 99", "'99' for '--max-depth"),
    render(
        "--min-contribution 2",
        "--min-contribution 2: must be in [0, 1]",
    ),
    render(
        "--min-contribution=-0.5",
        "--min-contribution -0.5: must be in [0, 1]",
    ),
    render(
        "--min-contribution nan",
        "--min-contribution NaN: must be in [0, 1]",
    ),
    render("--wave-size 0", "'0' for '--wave-size"),
    render("--film bogus", "'bogus' for '--film"),
    render("--geometry-access bda", "'bda' for '--geometry-access"),
    render("--atomics subgroup", "'subgroup' for '--atomics"),
    render(
        "--accel octree2",
        "'octree2' for '--accel <ACCEL>': unknown accelerator \"octree2\" (expected one of grid, bvh",
    ),
    render(
        "--accel top:bvh,top:grid",
        "'top:bvh,top:grid' for '--accel <ACCEL>': level top given twice",
    ),
    render(
        "--accel side:bvh",
        "unknown level \"side\" (expected top or mesh)",
    ),
    render("--bogus", "'--bogus'"),
    // Sampling and progressive rendering.
    render("--samples 0", "'0' for '--samples"),
    render("--samples 65", "'65' for '--samples"),
    render("--sampler foo", "unknown sampler \"foo\""),
    render("--filter foo", "unknown filter \"foo\""),
    render(
        "--filter-radius 0",
        "invalid sampling: filter_radius 0: must be in (0, 8] pixels",
    ),
    render(
        "--filter-radius -1",
        "invalid sampling: filter_radius -1: must be in (0, 8] pixels",
    ),
    render("--aa-depth 0", "'0' for '--aa-depth"),
    render(
        "--aa-threshold -1",
        "invalid sampling: aa_threshold -1: must be a number >= 0",
    ),
    render("--tile-size 0", "'0' for '--tile-size"),
    render(
        "--time-limit 0",
        "'0' for '--time-limit <SECONDS>': must be a positive number of seconds",
    ),
    render(
        "--time-limit -3",
        "'-3' for '--time-limit <SECONDS>': must be a positive number of seconds",
    ),
    render("--time-limit nan", "'nan' for '--time-limit"),
    render("--time-limit inf", "'inf' for '--time-limit"),
    render("--time-limit soon", "'soon' for '--time-limit"),
    command("render {scene}", "--output"),
    command("", "no command given"),
    command("paint", "'paint'"),
    // Output paths.
    render("", "output {out}: only .png and .exr are supported")
        .output("image.jpg", Before::Nothing)
        .whole(),
    render("", "output {out}: only .png and .exr are supported").output("out.jpg", Before::Nothing),
    render("", "output {out}: only .png and .exr are supported").output("image", Before::Nothing),
    render("", "output {out}: only .png and .exr are supported")
        .output("image.png.tmp", Before::Nothing),
    render("", "output {out}: only .png and .exr are supported")
        .output("image.exr.tmp", Before::Nothing),
    render("", "output {out}: directory {dir} does not exist")
        .output("image.png", Before::NoDirectory)
        .device(),
    render("", "output {out}: is a directory")
        .output("image.png", Before::Directory)
        .device(),
    // Device selection and device limits.
    render("--device 99", "no Vulkan device with index 99").device(),
    render("--device nosuchdevicename", "\"nosuchdevicename\"").device(),
    command("devices --device 99", "no Vulkan device with index 99").device(),
    command("devices --device nosuchdevicename", "\"nosuchdevicename\"").device(),
    // Farm tiles and devices.
    render(
        "--tile 3/2",
        "\"3/2\": tile 3 of 2 does not exist; tiles are numbered 0 to 1",
    )
    .output("tile.exr", Before::Nothing),
    render("--tile a/b", "\"a/b\": expected I/N").output("tile.exr", Before::Nothing),
    render("--tile 0/0", "\"0/0\": N must be at least 1").output("tile.exr", Before::Nothing),
    render("--tile 1", "\"1\": expected I/N").output("tile.exr", Before::Nothing),
    render("--tile 2/-4", "expected I/N").output("tile.exr", Before::Nothing),
    render(
        "--tile 0/2",
        "output {out}: a tile (--tile) is written as an OpenEXR tile file",
    ),
    render(
        "--tile 0/25",
        "invalid --tile: 0/25: an image 24 pixels high has at most 24 tiles",
    )
    .output("tile.exr", Before::Nothing),
    render(
        "--device 0 --devices all",
        "--device and --devices: give one of them",
    ),
    render(
        "--devices 99",
        "invalid --devices: \"99\": no Vulkan device with index 99",
    )
    .device(),
    render(
        "--devices 0,0",
        "invalid --devices: \"0,0\": names device 0 (",
    )
    .device(),
    render("--devices 0,", "invalid --devices: \"0,\": an empty entry").device(),
    render(
        "--devices nosuchdevicename",
        "no usable Vulkan device whose name contains \"nosuchdevicename\"",
    )
    .device(),
    command(
        "bench --suite grid --rung shade",
        "only suite kernels has rungs to choose",
    ),
    command("merge -o {out}", "required arguments were not provided"),
    command(
        "merge {dir}/none.exr -o {out}",
        "{dir}/none.exr: No such file or directory",
    ),
    command("merge {scene} -o {out}", "{scene}: not an OpenEXR file"),
    command(
        "merge {scene} -o {dir}/image.jpg",
        "only .png and .exr are supported",
    ),
    // Beyond what the host keeps of a frame: refused before any tracing.
    render(
        "--width 60000 --height 60000",
        "60000x60000 is 3600000000 pixels, above the 268435456 (16384x16384) an image may have",
    )
    .device(),
];

/// Every file and directory under `dir`, as paths relative to it, sorted.
fn tree(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            found.push(path.strip_prefix(dir).unwrap().display().to_string());
            if path.is_dir() {
                pending.push(path);
            }
        }
    }
    found.sort();
    found
}

/// Runs one row; `Err` says how it broke the contract.
fn run_case(row: usize, case: &Case) -> Result<(), String> {
    let tmp = TempDir::new(&format!("bad_input_{row}"));
    let scene = tmp.join("scene.toml");
    match case.scene {
        Input::Text(text) => std::fs::write(&scene, text).unwrap(),
        Input::Bytes(bytes) => std::fs::write(&scene, bytes).unwrap(),
        Input::Nothing => {}
        Input::Directory => std::fs::create_dir(&scene).unwrap(),
    }
    let dir = tmp.join("out");
    let output = dir.join(case.output);
    match case.before {
        Before::Nothing => std::fs::create_dir(&dir).unwrap(),
        Before::Image => {
            std::fs::create_dir(&dir).unwrap();
            std::fs::write(&output, OLD_IMAGE).unwrap();
        }
        Before::Directory => std::fs::create_dir_all(&output).unwrap(),
        Before::NoDirectory => {}
    }
    let fill = |s: &str| {
        s.replace("{scene}", &scene.display().to_string())
            .replace("{out}", &output.display().to_string())
            .replace("{dir}", &dir.display().to_string())
    };
    let files = tree(tmp.path());
    let args: Vec<String> = format!("{} {}", case.args, case.extra)
        .split_whitespace()
        .map(fill)
        .collect();
    let run = luch(&args);
    let fail = |why: String| Err(format!("luch {args:?}: {why}\n{}", run.describe()));

    if run.stderr.contains("panicked") {
        return fail("it panicked".into());
    }
    if run.code != Some(1) {
        return fail("expected exit code 1".into());
    }
    let lines = run.stderr_lines();
    if lines.len() != 1 {
        return fail(format!("{} lines on stderr, expected one", lines.len()));
    }
    let line = lines[0];
    if !line.starts_with("error") {
        return fail("the stderr line must start with `error`".into());
    }
    let fragment = fill(case.fragment);
    let count = line.matches(&fragment).count();
    if count != 1 {
        return fail(format!("{fragment:?} occurs {count} times, expected once"));
    }
    if case.whole && line != format!("error: {fragment}") {
        return fail(format!("expected exactly `error: {fragment}`"));
    }
    if let Some(at) = case.line {
        // `path:line:col: `
        let prefix = format!("{}:{at}:", scene.display());
        let col = line.find(&prefix).map(|i| {
            let after = &line[i + prefix.len()..];
            let digits = after.chars().take_while(char::is_ascii_digit).count();
            digits > 0 && after[digits..].starts_with(": ")
        });
        if col != Some(true) {
            return fail(format!("expected `{prefix}COL: `"));
        }
    }
    if tree(tmp.path()) != files {
        return fail(format!(
            "files changed: {:?} before, {:?} after",
            files,
            tree(tmp.path())
        ));
    }
    if matches!(case.before, Before::Image) && std::fs::read(&output).unwrap() != OLD_IMAGE {
        return fail("the image already at the output path was changed".into());
    }
    Ok(())
}

#[test]
fn bad_input_fails_cleanly() {
    // Rows that need a device are skipped without one (outside CI; under CI=true it fails).
    let have_device = devices_listing().is_some();
    let mut broken = Vec::new();
    for (row, case) in BAD_INPUT.iter().enumerate() {
        if case.device && !have_device {
            continue;
        }
        if let Err(why) = run_case(row, case) {
            broken.push(format!("row {row}: {why}"));
        }
    }
    assert!(
        broken.is_empty(),
        "{} of {} bad inputs broke the contract:\n\n{}",
        broken.len(),
        BAD_INPUT.len(),
        broken.join("\n\n")
    );
}

/// An image whose film just exceeds the chosen device's maxStorageBufferRange is refused with
/// a message naming that limit (the size depends on the device, so it is not a table row).
/// An image whose film is larger than one storage binding renders, in tiles: every pixel of an
/// empty scene is its background.
#[test]
fn image_beyond_storage_buffer_range_renders_in_tiles() {
    let listing = require_device!();
    let (_, _, range_mib) = chosen_device(listing);
    // 12 bytes of sample film per pixel; a square a little larger than one binding holds.
    let pixels_needed = (range_mib << 20) / 12 + 1;
    let side = ((pixels_needed as f64).sqrt().ceil() as u64).max(1) + 16;
    if range_mib == u64::MAX || side * side > 1 << 28 {
        eprintln!("note: the device's maxStorageBufferRange is beyond the largest image; skipping");
        return;
    }
    let dir = TempDir::new("image_beyond_storage_buffer_range");
    let scene = dir.write(
        "scene.toml",
        "background = [0.25, 0.5, 1.0]\n[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n",
    );
    let output = dir.out_dir().join("image.png");
    let side = side.to_string();
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
        OsStr::new("--width"),
        OsStr::new(&side),
        OsStr::new("--height"),
        OsStr::new(&side),
        OsStr::new("--max-depth"),
        OsStr::new("0"),
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let image = image::open(&output).unwrap().to_rgba8();
    assert_eq!(image.width().to_string(), side);
    // sRGB of 0.25, 0.5, 1.0.
    let expected = [137, 188, 255, 255];
    assert!(image.pixels().all(|p| p.0 == expected));
}

// ---------------------------------------------------------------------------------------------
// Good input

#[test]
fn renders_tiny_scene() {
    let _ = require_device!();
    let dir = TempDir::new("renders_tiny_scene");
    let scene = dir.write("scene.toml", TINY_SCENE);
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
        OsStr::new("--validate"),
    ]);
    let ctx = run.describe();
    assert!(!run.stderr.contains("panicked"), "panicked:\n{ctx}");
    assert_eq!(run.code, Some(0), "render failed:\n{ctx}");
    let lines = run.stdout_lines();
    assert_eq!(lines.len(), 1, "expected one summary line:\n{ctx}");
    assert_contains(lines[0], "Mrays/s");
    assert_contains(lines[0], "32x24");
    assert_eq!(entries(&out_dir), ["image.png"], "stray files:\n{ctx}");

    let bytes = std::fs::read(&output).unwrap();
    assert_eq!(png_size(&bytes), (32, 24));

    // The red sphere fills the centre; the corners see the black background.
    let image = image::load_from_memory(&bytes).unwrap().to_rgb8();
    assert_eq!(image.dimensions(), (32, 24));
    let centre = image.get_pixel(16, 12).0;
    assert!(
        centre[0] > 32 && centre[1] < 8 && centre[2] < 8,
        "centre pixel should be red, got {centre:?}"
    );
    let corner = image.get_pixel(0, 0).0;
    assert_eq!(corner, [0, 0, 0], "corner pixel should be background");
}

#[test]
fn cli_size_overrides_scene() {
    let _ = require_device!();
    let dir = TempDir::new("cli_size_overrides_scene");
    // Without a size in the file the scene would be 640x480.
    let scene = dir.write("scene.toml", tiny_scene_without_size());
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.PNG");
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
        OsStr::new("--width"),
        OsStr::new("40"),
        OsStr::new("--height"),
        OsStr::new("30"),
    ]);
    let ctx = run.describe();
    assert!(!run.stderr.contains("panicked"), "panicked:\n{ctx}");
    assert_eq!(run.code, Some(0), "render failed:\n{ctx}");
    assert_eq!(run.stdout_lines().len(), 1, "one summary line:\n{ctx}");
    assert_eq!(entries(&out_dir), ["image.PNG"], "stray files:\n{ctx}");
    assert_eq!(png_size(&std::fs::read(&output).unwrap()), (40, 30));
}

#[test]
fn render_options_at_their_bounds() {
    let listing = require_device!();
    let (index, _, _) = chosen_device(listing);
    let dir = TempDir::new("render_options_at_their_bounds");
    let scene = dir.write("scene.toml", TINY_SCENE);
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    let index = index.to_string();
    for extra in [
        &["--max-depth", "0", "--min-contribution", "1", "--linear"][..],
        &[
            "--max-depth",
            "16",
            "--min-contribution",
            "0",
            "--wave-size",
            "7",
        ][..],
        &["--device", &index, "--width", "1", "--height", "1"][..],
    ] {
        let _ = std::fs::remove_file(&output);
        let mut args = vec![
            OsStr::new("render"),
            scene.as_os_str(),
            OsStr::new("-o"),
            output.as_os_str(),
        ];
        args.extend(extra.iter().map(OsStr::new));
        let run = luch(&args);
        let ctx = format!("with {extra:?}: {}", run.describe());
        assert!(!run.stderr.contains("panicked"), "panicked {ctx}");
        assert_eq!(run.code, Some(0), "render failed {ctx}");
        assert_eq!(run.stdout_lines().len(), 1, "one summary line {ctx}");
        assert_eq!(entries(&out_dir), ["image.png"], "stray files {ctx}");
        let expected = if extra.contains(&"--width") {
            (1, 1)
        } else {
            (32, 24)
        };
        assert_eq!(
            png_size(&std::fs::read(&output).unwrap()),
            expected,
            "{ctx}"
        );
    }
}

/// `--geometry-access address` forces the device-address path that arrays beyond one binding
/// take; the picture is the same file, byte for byte, as through descriptor bindings.
#[test]
fn geometry_access_paths_write_the_same_png() {
    let _ = require_device!();
    let dir = TempDir::new("geometry_access_paths_write_the_same_png");
    let scene = dir.write("scene.toml", TINY_SCENE);
    let out_dir = dir.out_dir();
    let mut pngs = Vec::new();
    for access in ["descriptor", "address", "auto"] {
        let output = out_dir.join(format!("{access}.png"));
        let run = luch([
            OsStr::new("render"),
            scene.as_os_str(),
            OsStr::new("-o"),
            output.as_os_str(),
            OsStr::new("--geometry-access"),
            OsStr::new(access),
            OsStr::new("--validate"),
        ]);
        assert_eq!(run.code, Some(0), "{}", run.describe());
        pngs.push(std::fs::read(&output).unwrap());
    }
    assert!(pngs[0] == pngs[1], "address and descriptor PNGs differ");
    assert!(pngs[0] == pngs[2], "auto and descriptor PNGs differ");
}

/// The float film either works or is refused cleanly (not every device has float atomics).
#[test]
fn float_film_works_or_fails_cleanly() {
    let _ = require_device!();
    let dir = TempDir::new("float_film_works_or_fails_cleanly");
    let scene = dir.write("scene.toml", TINY_SCENE);
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
        OsStr::new("--film"),
        OsStr::new("float"),
    ]);
    if run.code == Some(0) {
        assert_eq!(run.stdout_lines().len(), 1, "{}", run.describe());
        assert_eq!(png_size(&std::fs::read(&output).unwrap()), (32, 24));
    } else {
        let error = assert_render_failed(&run, &output, &out_dir, &[]);
        assert_contains(&error, "float");
    }
}

#[test]
fn render_with_device_selected_by_name() {
    let listing = require_device!();
    let (_, name, _) = chosen_device(listing);
    // A case-changed prefix of the name must select the same device.
    let needle: String = name.chars().take(4).collect::<String>().to_uppercase();
    let dir = TempDir::new("render_with_device_selected_by_name");
    let scene = dir.write("scene.toml", TINY_SCENE);
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
        OsStr::new("--device"),
        OsStr::new(&needle),
    ]);
    let ctx = run.describe();
    assert_eq!(
        run.code,
        Some(0),
        "render with --device {needle:?} failed:\n{ctx}"
    );
    assert_eq!(png_size(&std::fs::read(&output).unwrap()), (32, 24));
}

#[test]
fn devices_lists_and_marks_one() {
    let _ = require_device!();
    let run = luch(["devices"]);
    let ctx = run.describe();
    assert!(!run.stderr.contains("panicked"), "panicked:\n{ctx}");
    assert_eq!(run.code, Some(0), "`luch devices` failed:\n{ctx}");
    let marked = run.stdout.lines().filter(|l| l.starts_with('*')).count();
    assert_eq!(
        marked, 1,
        "exactly one device must be marked with *:\n{ctx}"
    );
}

#[test]
fn devices_marks_the_selected_index() {
    let listing = require_device!();
    let (index, _, _) = chosen_device(listing);
    let run = luch(["devices", "--device", &index.to_string()]);
    let ctx = run.describe();
    assert_eq!(run.code, Some(0), "{ctx}");
    let marked: Vec<&str> = run.stdout.lines().filter(|l| l.starts_with('*')).collect();
    assert_eq!(marked.len(), 1, "{ctx}");
    assert!(
        marked[0].starts_with(&format!("* {index}:")),
        "device {index} should be marked:\n{ctx}"
    );
}

#[test]
fn help_and_version() {
    for args in [
        &["--help"][..],
        &["-h"][..],
        &["render", "--help"][..],
        &["devices", "--help"][..],
        &["help", "render"][..],
        &["--version"][..],
    ] {
        let run = luch(args);
        let ctx = format!("luch {args:?}: {}", run.describe());
        assert_eq!(run.code, Some(0), "{ctx}");
        assert!(!run.stdout.trim().is_empty(), "nothing on stdout: {ctx}");
        assert!(!run.stderr.contains("panicked"), "{ctx}");
    }
    let run = luch(["render", "--help"]);
    for option in [
        "--output",
        "--width",
        "--height",
        "--max-depth",
        "--min-contribution",
        "--device",
        "--validate",
        "--linear",
        "--film",
        "--wave-size",
        "--samples",
        "--time-limit",
        "--quiet",
        "Ctrl-C",
        ".exr",
    ] {
        assert_contains(&run.stdout, option);
    }
}
