//! End-to-end tests of the `luch` command line.
//!
//! Bad input (scene files, command-line values, device selection, output paths) must give
//! exactly one non-empty line on stderr starting with `error`, exit code 1, no panic, and no
//! output file or leftover temporary file. Good input must render a PNG of the right size and
//! print one summary line.
//!
//! Tests that need a Vulkan device (lavapipe is enough) print a note and pass when there is
//! none, unless the environment variable `CI` is `true`, where they fail.

mod cli_support;

use std::ffi::OsStr;
use std::path::Path;

use cli_support::{
    assert_contains, assert_error_line, entries, luch, png_size, require_device, Run, TempDir,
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
// Bad scene files: each message names the file, the line and the field.

/// Writes `text` as a scene, renders it, and checks that the run failed cleanly with an error
/// at `path:line:col:` that contains every one of `needles`. `marker` must be on `line` of
/// `text` (this guards the test itself against edits that shift lines).
fn scene_error(test: &str, text: &str, line: usize, marker: &str, needles: &[&str]) {
    let text_line = text.lines().nth(line - 1).unwrap_or("");
    assert!(
        text_line.contains(marker),
        "test bug: line {line} of the scene is {text_line:?}, expected it to contain {marker:?}"
    );
    let dir = TempDir::new(test);
    let scene = dir.write("scene.toml", text);
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
    ]);
    let error = assert_render_failed(&run, &output, &out_dir, &[]);
    let prefix = format!("{}:{line}:", scene.display());
    assert_contains(&error, &prefix);
    // The column follows the line: `path:line:col: `.
    let after = &error[error.find(&prefix).unwrap() + prefix.len()..];
    let col: String = after.chars().take_while(|c| c.is_ascii_digit()).collect();
    assert!(
        !col.is_empty() && after[col.len()..].starts_with(": "),
        "expected `{prefix}COL: ` in:\n{error}"
    );
    for needle in needles {
        assert_contains(&error, needle);
    }
}

#[test]
fn missing_scene_file() {
    let dir = TempDir::new("missing_scene_file");
    let scene = dir.join("does-not-exist.toml");
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
    ]);
    let error = assert_render_failed(&run, &output, &out_dir, &[]);
    assert_contains(&error, &scene.display().to_string());
}

#[test]
fn scene_path_is_a_directory() {
    let dir = TempDir::new("scene_path_is_a_directory");
    let scene = dir.join("scene.toml");
    std::fs::create_dir(&scene).unwrap();
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
    ]);
    let error = assert_render_failed(&run, &output, &out_dir, &[]);
    assert_contains(&error, &scene.display().to_string());
}

/// The reason of an I/O error should appear once, not once per level of the error chain.
#[test]
fn io_error_reason_is_not_repeated() {
    let dir = TempDir::new("io_error_reason_is_not_repeated");
    let missing = dir.join("does-not-exist.toml");
    let is_dir = dir.join("a-directory.toml");
    std::fs::create_dir(&is_dir).unwrap();
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    for (scene, reason) in [
        (&missing, "No such file or directory"),
        (&is_dir, "directory"),
    ] {
        let run = luch([
            OsStr::new("render"),
            scene.as_os_str(),
            OsStr::new("-o"),
            output.as_os_str(),
        ]);
        let error = assert_render_failed(&run, &output, &out_dir, &[]);
        let shown = scene.display().to_string();
        let after_path = &error[error.find(&shown).unwrap() + shown.len()..];
        assert_eq!(
            after_path.matches(reason).count(),
            1,
            "the I/O reason {reason:?} should appear exactly once in:\n{error}"
        );
    }
}

#[test]
fn scene_not_utf8() {
    let dir = TempDir::new("scene_not_utf8");
    let scene = dir.write("scene.toml", b"\xff\xfe[camera]\n");
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
    ]);
    let error = assert_render_failed(&run, &output, &out_dir, &[]);
    assert_contains(&error, &scene.display().to_string());
    assert_contains(&error, "UTF-8");
}

#[test]
fn toml_syntax_error() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = = [0.0, 0.0, 0.0]
width = 32
height = 24
";
    scene_error("toml_syntax_error", text, 3, "look_at = =", &["TOML"]);
}

#[test]
fn toml_unterminated_array() {
    // The parser notices the missing `]` where the next line starts.
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0
width = 32
height = 24
";
    scene_error("toml_unterminated_array", text, 4, "width", &["TOML"]);
}

#[test]
fn toml_duplicate_key() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
width = 32
width = 24
";
    scene_error("toml_duplicate_key", text, 5, "width = 24", &["width"]);
}

#[test]
fn unknown_top_level_field() {
    let text = "\
background = [0.0, 0.0, 0.0]
backgroud = [0.1, 0.1, 0.1]

[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
";
    scene_error(
        "unknown_top_level_field",
        text,
        2,
        "backgroud",
        &["backgroud", "unknown field"],
    );
}

#[test]
fn unknown_field_in_camera() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
zoom = 2.0
";
    scene_error(
        "unknown_field_in_camera",
        text,
        4,
        "zoom",
        &["camera.zoom", "unknown field"],
    );
}

#[test]
fn unknown_field_in_object() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[[objects]]
type = \"sphere\"
center = [0.0, 0.0, 0.0]
radiu = 1.0
";
    scene_error(
        "unknown_field_in_object",
        text,
        8,
        "radiu",
        &["objects[0].radiu", "unknown field"],
    );
}

#[test]
fn unknown_field_in_inline_table() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[materials.board]
checker = { colors = [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]], sise = 0.5 }
";
    scene_error(
        "unknown_field_in_inline_table",
        text,
        6,
        "sise",
        &["sise", "unknown field"],
    );
}

#[test]
fn unknown_material_name() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[materials.red]
color = [1.0, 0.0, 0.0]

[[objects]]
type = \"sphere\"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = \"gold\"
";
    scene_error(
        "unknown_material_name",
        text,
        12,
        "gold",
        &["objects[0].material", "gold"],
    );
}

#[test]
fn unknown_object_type() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[[objects]]
type = \"cube\"
center = [0.0, 0.0, 0.0]
";
    scene_error(
        "unknown_object_type",
        text,
        6,
        "cube",
        &["objects[0].type", "cube"],
    );
}

#[test]
fn missing_required_field() {
    // A missing field is reported at the table that lacks it.
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[[objects]]
type = \"sphere\"
center = [0.0, 0.0, 0.0]
";
    scene_error(
        "missing_required_field",
        text,
        5,
        "[[objects]]",
        &["objects[0].radius", "missing"],
    );
}

#[test]
fn wrong_type() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[[objects]]
type = \"sphere\"
center = [0.0, 0.0, 0.0]
radius = \"big\"
";
    scene_error(
        "wrong_type",
        text,
        8,
        "radius",
        &["objects[0].radius", "number"],
    );
}

#[test]
fn wrong_vector_length() {
    let text = "\
[camera]
position = [0.0, 0.0]
look_at = [0.0, 0.0, 0.0]
";
    scene_error(
        "wrong_vector_length",
        text,
        2,
        "position",
        &["camera.position", "3"],
    );
}

#[test]
fn nan_coordinate() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[[objects]]
type = \"sphere\"
center = [nan, 0.0, 0.0]
radius = 1.0
";
    scene_error(
        "nan_coordinate",
        text,
        7,
        "nan",
        &["objects[0].center[0]", "nan"],
    );
}

#[test]
fn inf_coordinate() {
    let text = "\
[camera]
position = [0.0, inf, 5.0]
look_at = [0.0, 0.0, 0.0]
";
    scene_error(
        "inf_coordinate",
        text,
        2,
        "inf",
        &["camera.position[1]", "inf"],
    );
}

#[test]
fn negative_inf_light_position() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[[lights]]
position = [-inf, 5.0, 5.0]
";
    scene_error(
        "negative_inf_light_position",
        text,
        6,
        "-inf",
        &["lights[0].position[0]", "inf"],
    );
}

#[test]
fn number_beyond_f32() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[[objects]]
type = \"sphere\"
center = [0.0, 0.0, 0.0]
radius = 1e39
";
    scene_error(
        "number_beyond_f32",
        text,
        8,
        "1e39",
        &["objects[0].radius", "range"],
    );
}

#[test]
fn negative_radius() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[[objects]]
type = \"sphere\"
center = [0.0, 0.0, 0.0]
radius = -1.0
";
    scene_error(
        "negative_radius",
        text,
        8,
        "radius = -1.0",
        &["objects[0].radius", "-1"],
    );
}

#[test]
fn zero_radius_second_object() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[[objects]]
type = \"sphere\"
center = [0.0, 0.0, 0.0]
radius = 1.0

[[objects]]
type = \"sphere\"
center = [2.0, 0.0, 0.0]
radius = 0
";
    scene_error(
        "zero_radius_second_object",
        text,
        13,
        "radius = 0",
        &["objects[1].radius"],
    );
}

#[test]
fn zero_length_up() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 0.0]
";
    scene_error("zero_length_up", text, 4, "up", &["camera.up"]);
}

#[test]
fn zero_view_direction() {
    let text = "\
[camera]
position = [1.0, 2.0, 3.0]
look_at = [1.0, 2.0, 3.0]
up = [0.0, 1.0, 0.0]
";
    scene_error(
        "zero_view_direction",
        text,
        3,
        "look_at",
        &["camera.look_at", "camera.position"],
    );
}

#[test]
fn view_direction_parallel_to_up() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]
";
    scene_error(
        "view_direction_parallel_to_up",
        text,
        4,
        "up",
        &["camera.up", "parallel"],
    );
}

#[test]
fn view_direction_parallel_to_default_up() {
    // No `up`: the default [0, 1, 0] is parallel to looking straight down.
    let text = "\
[camera]
position = [0.0, 5.0, 0.0]
look_at = [0.0, 0.0, 0.0]
";
    scene_error(
        "view_direction_parallel_to_default_up",
        text,
        3,
        "look_at",
        &["camera", "parallel"],
    );
}

#[test]
fn zero_width_in_file() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
width = 0
height = 24
";
    scene_error(
        "zero_width_in_file",
        text,
        4,
        "width = 0",
        &["camera.width"],
    );
}

#[test]
fn negative_height_in_file() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]
width = 32
height = -24
";
    scene_error(
        "negative_height_in_file",
        text,
        5,
        "height = -24",
        &["camera.height"],
    );
}

#[test]
fn max_depth_too_large_in_file() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[render]
max_depth = 99
";
    scene_error(
        "max_depth_too_large_in_file",
        text,
        6,
        "max_depth",
        &["render.max_depth", "99"],
    );
}

#[test]
fn min_contribution_out_of_range_in_file() {
    let text = "\
[camera]
position = [0.0, 0.0, 5.0]
look_at = [0.0, 0.0, 0.0]

[render]
min_contribution = 2.0
";
    scene_error(
        "min_contribution_out_of_range_in_file",
        text,
        6,
        "min_contribution",
        &["render.min_contribution"],
    );
}

#[test]
fn missing_camera() {
    let text = "\
background = [0.0, 0.0, 0.0]
";
    scene_error("missing_camera", text, 1, "background", &["camera"]);
}

/// A failed render must not touch an image that is already at the output path.
#[test]
fn failure_keeps_existing_output() {
    let dir = TempDir::new("failure_keeps_existing_output");
    let scene = dir.write(
        "scene.toml",
        "[camera]\nposition = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 5.0]\n",
    );
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    std::fs::write(&output, b"previous image").unwrap();
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
    ]);
    assert_error_line(&run);
    assert_eq!(std::fs::read(&output).unwrap(), b"previous image");
    assert_eq!(entries(&out_dir), ["image.png"]);
}

// ---------------------------------------------------------------------------------------------
// Bad command-line values

/// Renders the tiny scene with extra arguments and expects a clean failure.
fn cli_error(test: &str, extra: &[&str]) -> String {
    let dir = TempDir::new(test);
    let scene = dir.write("scene.toml", TINY_SCENE);
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    let mut args = vec![
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
    ];
    args.extend(extra.iter().map(OsStr::new));
    let run = luch(&args);
    assert_render_failed(&run, &output, &out_dir, &[])
}

#[test]
fn cli_width_zero() {
    let error = cli_error("cli_width_zero", &["--width", "0"]);
    assert_contains(&error, "--width");
}

#[test]
fn cli_height_zero() {
    let error = cli_error("cli_height_zero", &["--height", "0"]);
    assert_contains(&error, "--height");
}

#[test]
fn cli_width_not_a_number() {
    let error = cli_error("cli_width_not_a_number", &["--width", "abc"]);
    assert_contains(&error, "--width");
}

#[test]
fn cli_width_negative() {
    let error = cli_error("cli_width_negative", &["--width=-5"]);
    assert_contains(&error, "--width");
}

#[test]
fn cli_max_depth_too_large() {
    let error = cli_error("cli_max_depth_too_large", &["--max-depth", "99"]);
    assert_contains(&error, "--max-depth");
    assert_contains(&error, "99");
}

#[test]
fn cli_min_contribution_too_large() {
    let error = cli_error(
        "cli_min_contribution_too_large",
        &["--min-contribution", "2"],
    );
    assert_contains(&error, "--min-contribution");
}

#[test]
fn cli_min_contribution_negative() {
    let error = cli_error(
        "cli_min_contribution_negative",
        &["--min-contribution=-0.5"],
    );
    assert_contains(&error, "--min-contribution");
}

#[test]
fn cli_min_contribution_nan() {
    let error = cli_error("cli_min_contribution_nan", &["--min-contribution", "nan"]);
    assert_contains(&error, "--min-contribution");
}

#[test]
fn cli_wave_size_zero() {
    let error = cli_error("cli_wave_size_zero", &["--wave-size", "0"]);
    assert_contains(&error, "--wave-size");
}

#[test]
fn cli_unknown_film() {
    let error = cli_error("cli_unknown_film", &["--film", "bogus"]);
    assert_contains(&error, "--film");
}

#[test]
fn cli_unknown_option() {
    let error = cli_error("cli_unknown_option", &["--bogus"]);
    assert_contains(&error, "--bogus");
}

#[test]
fn cli_missing_output_option() {
    let dir = TempDir::new("cli_missing_output_option");
    let scene = dir.write("scene.toml", TINY_SCENE);
    let run = luch([OsStr::new("render"), scene.as_os_str()]);
    let error = assert_error_line(&run);
    // The one line must say what is missing.
    assert_contains(&error, "--output");
    assert_eq!(entries(dir.path()), ["scene.toml"]);
}

#[test]
fn cli_no_arguments() {
    let run = luch(Vec::<&str>::new());
    assert_error_line(&run);
}

#[test]
fn cli_unknown_subcommand() {
    let error = assert_error_line(&luch(["paint"]));
    assert_contains(&error, "paint");
}

#[test]
fn output_with_other_extension() {
    for (i, name) in ["image.jpg", "image", "image.png.tmp"].iter().enumerate() {
        let dir = TempDir::new(&format!("output_with_other_extension_{i}"));
        let scene = dir.write("scene.toml", TINY_SCENE);
        let out_dir = dir.out_dir();
        let output = out_dir.join(name);
        let run = luch([
            OsStr::new("render"),
            scene.as_os_str(),
            OsStr::new("-o"),
            output.as_os_str(),
        ]);
        let error = assert_render_failed(&run, &output, &out_dir, &[]);
        assert_contains(&error, "png");
    }
}

#[test]
fn output_in_missing_directory() {
    let _ = require_device!();
    let dir = TempDir::new("output_in_missing_directory");
    let scene = dir.write("scene.toml", TINY_SCENE);
    let output = dir.join("no-such-dir").join("image.png");
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
    ]);
    let error = assert_render_failed(&run, &output, dir.path(), &["scene.toml"]);
    assert_contains(&error, "no-such-dir");
}

#[test]
fn output_path_is_a_directory() {
    let _ = require_device!();
    let dir = TempDir::new("output_path_is_a_directory");
    let scene = dir.write("scene.toml", TINY_SCENE);
    let out_dir = dir.out_dir();
    let output = out_dir.join("image.png");
    std::fs::create_dir(&output).unwrap();
    let run = luch([
        OsStr::new("render"),
        scene.as_os_str(),
        OsStr::new("-o"),
        output.as_os_str(),
    ]);
    let error = assert_error_line(&run);
    assert_contains(&error, &output.display().to_string());
    assert!(output.is_dir(), "the directory at the output path is gone");
    assert!(
        entries(&output).is_empty(),
        "files written into the directory"
    );
    assert_eq!(
        entries(&out_dir),
        ["image.png"],
        "temporary files left behind"
    );
}

// ---------------------------------------------------------------------------------------------
// Device selection and device limits

#[test]
fn device_index_out_of_range() {
    let _ = require_device!();
    let error = cli_error("device_index_out_of_range", &["--device", "99"]);
    assert_contains(&error, "99");
}

#[test]
fn device_name_not_found() {
    let _ = require_device!();
    let error = cli_error("device_name_not_found", &["--device", "nosuchdevicename"]);
    assert_contains(&error, "nosuchdevicename");
}

#[test]
fn devices_with_bad_selection() {
    let _ = require_device!();
    for sel in ["99", "nosuchdevicename"] {
        let run = luch(["devices", "--device", sel]);
        let error = assert_error_line(&run);
        assert_contains(&error, sel);
    }
}

/// 60000x60000 is beyond every device (and beyond the renderer's 32-bit pixel indexing): it must
/// be refused up front with a message that mentions the limit, not fault the GPU.
#[test]
fn image_beyond_device_limits() {
    let _ = require_device!();
    let error = cli_error(
        "image_beyond_device_limits",
        &["--width", "60000", "--height", "60000"],
    );
    assert_contains(&error, "60000");
    let lower = error.to_lowercase();
    assert!(
        ["limit", "max", "exceed", "above", "at most"]
            .iter()
            .any(|w| lower.contains(w)),
        "the error should mention the limit that 60000x60000 is beyond, got:\n{error}"
    );
}

/// An image whose film just exceeds the chosen device's maxStorageBufferRange is refused with
/// a message naming that limit.
#[test]
fn image_beyond_storage_buffer_range() {
    let listing = require_device!();
    let (_, _, range_mib) = chosen_device(listing);
    // 12 bytes of film per pixel; a square a little larger than what fits.
    let pixels_needed = (range_mib << 20) / 12 + 1;
    let side = ((pixels_needed as f64).sqrt().ceil() as u64).max(1) + 16;
    if range_mib == u64::MAX || side * side > u64::from(u32::MAX) / 4 {
        eprintln!("note: cannot tell the device's maxStorageBufferRange; skipping");
        return;
    }
    let side = side.to_string();
    let error = cli_error(
        "image_beyond_storage_buffer_range",
        &["--width", &side, "--height", &side],
    );
    assert_contains(&error, "maxStorageBufferRange");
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

#[test]
fn cli_unknown_geometry_access() {
    let error = cli_error("cli_unknown_geometry_access", &["--geometry-access", "bda"]);
    assert_contains(&error, "--geometry-access");
    assert_contains(&error, "bda");
}

#[test]
fn cli_unknown_atomics() {
    let error = cli_error("cli_unknown_atomics", &["--atomics", "subgroup"]);
    assert_contains(&error, "--atomics");
    assert_contains(&error, "subgroup");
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
    ] {
        assert_contains(&run.stdout, option);
    }
}
