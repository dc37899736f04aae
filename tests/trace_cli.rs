//! `luch trace` end to end: hits in input order with object, triangle and barycentrics; any-hit;
//! malformed ray lines and bad meshes as one-line errors with exit code 1.

mod cli_support;

use std::path::Path;

use cli_support::{assert_error_containing, luch, require_device, Run, TempDir};

/// A unit quad in z = 0 made of one `f` with four corners: triangles 0 = (1,2,3), 1 = (1,3,4).
const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";

/// Traces `rays` (written to `rays.csv`) against `scene` into `hits.csv`; the run and the CSV
/// written (empty when none).
fn trace(dir: &TempDir, scene: &Path, rays: &str, any: bool) -> (Run, String) {
    let extra: &[&str] = if any { &["--any-hit"] } else { &[] };
    trace_with(dir, scene, rays, extra)
}

/// [`trace`] with `extra` arguments.
fn trace_with(dir: &TempDir, scene: &Path, rays: &str, extra: &[&str]) -> (Run, String) {
    let rays = dir.write("rays.csv", rays);
    let out = dir.join("hits.csv");
    let mut args: Vec<&Path> = vec![
        Path::new("trace"),
        Path::new("--scene"),
        scene,
        Path::new("--rays"),
        &rays,
        Path::new("-o"),
        &out,
    ];
    args.extend(extra.iter().map(Path::new));
    let run = luch(&args);
    let csv = std::fs::read_to_string(&out).unwrap_or_default();
    (run, csv)
}

fn fields(line: &str) -> Vec<f64> {
    line.split(',').map(|f| f.parse::<f64>().unwrap()).collect()
}

#[test]
fn bare_obj_hits_in_input_order_with_triangle_and_barycentrics() {
    require_device!();
    let dir = TempDir::new("bare");
    let obj = dir.write("quad.obj", QUAD);
    // Header; a hit on triangle 0; a miss; a hit on triangle 1 with an unnormalised direction
    // (t in its units); the same ray with a tmax short of the quad.
    let rays = "ox,oy,oz,dx,dy,dz,tmax\n0.75,0.25,2,0,0,-1\n5,5,2,0,0,-1\n0.25,0.75,2,0,0,-4\n0.25,0.75,2,0,0,-4,0.4\n";
    let (run, csv) = trace(&dir, &obj, rays, false);
    assert_eq!(run.code, Some(0), "{}", run.describe());
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "t,object,primitive,u,v");
    assert_eq!(lines.len(), 5, "{csv}");
    let h = fields(lines[1]);
    assert!(
        (h[0] - 2.0).abs() < 1e-5 && h[1] == 0.0 && h[2] == 0.0,
        "{csv}"
    );
    // Triangle 0 = (v1, v2, v3): the point (0.75, 0.25) = 0.25·v1 + 0.5·v2 + 0.25·v3.
    assert!(
        (h[3] - 0.5).abs() < 1e-5 && (h[4] - 0.25).abs() < 1e-5,
        "{csv}"
    );
    assert_eq!(lines[2], "inf,-1,-1,0,0");
    let h = fields(lines[3]);
    assert!(
        (h[0] - 0.5).abs() < 1e-5 && h[2] == 1.0,
        "t in units of the direction, triangle 1: {csv}"
    );
    assert_eq!(lines[4], "inf,-1,-1,0,0", "tmax 0.4 stops short of t = 0.5");

    let (run, csv) = trace(&dir, &obj, rays, true);
    assert_eq!(run.code, Some(0), "{}", run.describe());
    assert_eq!(csv, "hit\n1\n0\n1\n0\n");
}

/// `--accel` picks the structure of each level; the hits are the same through each.
#[test]
fn every_accelerator_finds_the_same_hits() {
    require_device!();
    let dir = TempDir::new("accel");
    let obj = dir.write("quad.obj", QUAD);
    let rays = "0.75,0.25,2,0,0,-1\n5,5,2,0,0,-1\n0.25,0.75,2,0,0,-4\n0.25,0.75,2,0,0,-4,0.4\n\
                0.5,0.5,-1,0.1,0.2,1\n1,1,1,-1,-1,-1\n";
    let (run, grid) = trace_with(&dir, &obj, rays, &["--accel", "grid"]);
    assert_eq!(run.code, Some(0), "{}", run.describe());
    assert_eq!(grid.lines().count(), 7, "{grid}");
    assert_eq!(
        grid.lines().filter(|l| !l.starts_with("inf")).count(),
        5,
        "{grid}"
    );
    for accel in [
        "bvh",
        "kdtree",
        "octree",
        "top:bvh,mesh:grid",
        "top:grid,mesh:octree",
    ] {
        let (run, csv) = trace_with(&dir, &obj, rays, &["--accel", accel]);
        assert_eq!(run.code, Some(0), "{accel}: {}", run.describe());
        assert_eq!(csv, grid, "--accel {accel}");
    }
}

#[test]
fn instances_report_their_scene_object_index() {
    require_device!();
    let dir = TempDir::new("instances");
    dir.write("quad.obj", QUAD);
    let scene = dir.write(
        "s.toml",
        r#"
[camera]
position = [0, 0, 5]
look_at = [0, 0, 0]
[[objects]]
type = "sphere"
center = [10, 10, 10]
radius = 1
[[objects]]
type = "mesh"
path = "quad.obj"
[[objects]]
type = "mesh"
path = "quad.obj"
translate = [3, 0, 0]
scale = 2
"#,
    );
    let (run, csv) = trace(
        &dir,
        &scene,
        "3.5,1.5,1,0,0,-1\n0.5,0.1,1,0,0,-1\n10,10,0,0,0,1\n",
        false,
    );
    assert_eq!(run.code, Some(0), "{}", run.describe());
    let lines: Vec<&str> = csv.lines().collect();
    let second = fields(lines[1]);
    // (3.5, 1.5) lies in the second instance (x in [3, 5], y in [0, 2]), its triangle 1.
    assert_eq!((second[1], second[2]), (2.0, 1.0), "{csv}");
    assert!((second[0] - 1.0).abs() < 1e-5);
    assert_eq!(fields(lines[2])[1], 1.0, "{csv}");
    let sphere = fields(lines[3]);
    assert_eq!(sphere[1], 0.0);
    assert!((sphere[0] - 9.0).abs() < 1e-4, "{csv}");
}

/// The one-line-error contract of a `trace` run, whose stdout must hold no line either.
fn assert_one_line_error(run: &Run, needles: &[&str]) {
    assert_error_containing(run, needles);
    assert!(
        run.stdout_lines().is_empty(),
        "expected nothing on stdout:\n{}",
        run.describe()
    );
}

#[test]
fn malformed_ray_lines_are_errors_naming_the_line() {
    let dir = TempDir::new("malformed");
    let obj = dir.write("quad.obj", QUAD);
    for (rays, line, what) in [
        ("0,0,1,0,0,-1\n0,0,1,0,0\n", 2, "6 or 7"),
        (
            "ox,oy,oz,dx,dy,dz\n0,0,1,0,0,-1\n1,x,1,0,0,-1\n",
            3,
            "column 2",
        ),
        ("0,0,1,0,0,0\n", 1, "direction is zero"),
        ("0,0,1,0,0,-1,-2\n", 1, "tmax"),
        ("0,0,nan,0,0,-1\n", 1, "column 3"),
    ] {
        let (run, csv) = trace(&dir, &obj, rays, false);
        assert_one_line_error(&run, &[&format!("rays.csv:{line}:"), what]);
        assert!(csv.is_empty(), "no output on error");
    }
}

#[test]
fn bad_meshes_are_one_line_errors() {
    let dir = TempDir::new("badmesh");
    let scene_for = |mesh: &str| {
        format!("[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[[objects]]\ntype = \"mesh\"\npath = \"{mesh}\"\n")
    };
    let scene = dir.write("missing.toml", scene_for("nowhere.obj"));
    let (run, _) = trace(&dir, &scene, "0,0,1,0,0,-1\n", false);
    assert_one_line_error(&run, &["missing.toml:6:", "nowhere.obj"]);

    dir.write("bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    let scene = dir.write("bad_index.toml", scene_for("bad_index.obj"));
    let (run, _) = trace(&dir, &scene, "0,0,1,0,0,-1\n", false);
    assert_one_line_error(&run, &["bad_index.obj:4:"]);

    dir.write("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    let scene = dir.write("nan.toml", scene_for("nan.obj"));
    let (run, _) = trace(&dir, &scene, "0,0,1,0,0,-1\n", false);
    assert_one_line_error(&run, &["nan.obj:2:"]);

    dir.write("empty.obj", "v 0 0 0\n");
    let scene = dir.write("empty.toml", scene_for("empty.obj"));
    let (run, _) = trace(&dir, &scene, "0,0,1,0,0,-1\n", false);
    assert_one_line_error(&run, &["empty.obj", "no triangles"]);
}

#[test]
fn degenerate_triangles_are_skipped_with_a_counted_warning() {
    require_device!();
    let dir = TempDir::new("degenerate");
    let obj = dir.write(
        "deg.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 2 2 0\nf 1 2 3\nf 1 3 4\nf 1 1 2\n",
    );
    let (run, csv) = trace(&dir, &obj, "0.9,0.5,1,0,0,-1\n", false);
    assert_eq!(run.code, Some(0), "{}", run.describe());
    let log = run.stdout + &run.stderr;
    assert!(
        log.contains("warn") && log.contains('2'),
        "a warning counting the degenerate triangles: {log}"
    );
    assert_eq!(fields(csv.lines().nth(1).unwrap())[2], 0.0);
}

#[test]
fn bad_grid_density_is_a_one_line_error() {
    require_device!();
    let dir = TempDir::new("density");
    let obj = dir.write("quad.obj", QUAD);
    let rays = dir.write("rays.csv", "0,0,1,0,0,-1\n");
    let out = dir.join("hits.csv");
    for density in ["0", "-2", "nan"] {
        let grid_density = format!("--grid-density={density}");
        let args: [&Path; 8] = [
            Path::new("trace"),
            Path::new("--scene"),
            &obj,
            Path::new("--rays"),
            &rays,
            Path::new("-o"),
            &out,
            Path::new(&grid_density),
        ];
        let run = luch(args);
        assert_error_containing(&run, &["grid density"]);
        assert!(!out.exists());
    }
}
