//! `luch trace` end to end: hits in input order with object, triangle and barycentrics; any-hit;
//! malformed ray lines and bad meshes as one-line errors with exit code 1.

use std::path::{Path, PathBuf};
use std::process::Command;

struct Dir(PathBuf);

impl Dir {
    fn new(name: &str) -> Dir {
        let path = std::env::temp_dir().join(format!("luch-trace-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        Dir(path)
    }
    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn luch(args: &[&Path]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .output()
        .expect("run luch");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn has_device() -> bool {
    let ok = Command::new(env!("CARGO_BIN_EXE_luch"))
        .arg("devices")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok && std::env::var("CI").as_deref() == Ok("true") {
        panic!("CI=true needs a Vulkan device");
    }
    ok
}

/// A unit quad in z = 0 made of one `f` with four corners: triangles 0 = (1,2,3), 1 = (1,3,4).
const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";

fn trace(dir: &Dir, scene: &Path, rays: &str, any: bool) -> (i32, String, String) {
    let rays = dir.write("rays.csv", rays);
    let out = dir.path("hits.csv");
    let mut args: Vec<&Path> = vec![
        Path::new("trace"),
        Path::new("--scene"),
        scene,
        Path::new("--rays"),
        &rays,
        Path::new("-o"),
        &out,
    ];
    if any {
        args.push(Path::new("--any-hit"));
    }
    let (code, stdout, stderr) = luch(&args);
    let csv = std::fs::read_to_string(&out).unwrap_or_default();
    (code, csv, stdout + &stderr)
}

fn fields(line: &str) -> Vec<f64> {
    line.split(',').map(|f| f.parse::<f64>().unwrap()).collect()
}

#[test]
fn bare_obj_hits_in_input_order_with_triangle_and_barycentrics() {
    if !has_device() {
        return;
    }
    let dir = Dir::new("bare");
    let obj = dir.write("quad.obj", QUAD);
    // Header; a hit on triangle 0; a miss; a hit on triangle 1 with an unnormalised direction
    // (t in its units); the same ray with a tmax short of the quad.
    let rays = "ox,oy,oz,dx,dy,dz,tmax\n0.75,0.25,2,0,0,-1\n5,5,2,0,0,-1\n0.25,0.75,2,0,0,-4\n0.25,0.75,2,0,0,-4,0.4\n";
    let (code, csv, log) = trace(&dir, &obj, rays, false);
    assert_eq!(code, 0, "{log}");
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

    let (code, csv, log) = trace(&dir, &obj, rays, true);
    assert_eq!(code, 0, "{log}");
    assert_eq!(csv, "hit\n1\n0\n1\n0\n");
}

#[test]
fn instances_report_their_scene_object_index() {
    if !has_device() {
        return;
    }
    let dir = Dir::new("instances");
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
    let (code, csv, log) = trace(
        &dir,
        &scene,
        "3.5,1.5,1,0,0,-1\n0.5,0.1,1,0,0,-1\n10,10,0,0,0,1\n",
        false,
    );
    assert_eq!(code, 0, "{log}");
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

fn assert_one_line_error(code: i32, log: &str, needles: &[&str]) {
    assert_eq!(code, 1, "{log}");
    let lines: Vec<&str> = log.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line: {log}");
    assert!(lines[0].starts_with("error"), "{log}");
    assert!(!log.contains("panicked"));
    for n in needles {
        assert!(lines[0].contains(n), "{:?} lacks {n:?}", lines[0]);
    }
}

#[test]
fn malformed_ray_lines_are_errors_naming_the_line() {
    let dir = Dir::new("malformed");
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
        let (code, csv, log) = trace(&dir, &obj, rays, false);
        assert_one_line_error(code, &log, &[&format!("rays.csv:{line}:"), what]);
        assert!(csv.is_empty(), "no output on error");
    }
}

#[test]
fn bad_meshes_are_one_line_errors() {
    let dir = Dir::new("badmesh");
    let scene_for = |mesh: &str| {
        format!("[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[[objects]]\ntype = \"mesh\"\npath = \"{mesh}\"\n")
    };
    let scene = dir.write("missing.toml", &scene_for("nowhere.obj"));
    let (code, _, log) = trace(&dir, &scene, "0,0,1,0,0,-1\n", false);
    assert_one_line_error(code, &log, &["missing.toml:6:", "nowhere.obj"]);

    dir.write("bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    let scene = dir.write("bad_index.toml", &scene_for("bad_index.obj"));
    let (code, _, log) = trace(&dir, &scene, "0,0,1,0,0,-1\n", false);
    assert_one_line_error(code, &log, &["bad_index.obj:4:"]);

    dir.write("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    let scene = dir.write("nan.toml", &scene_for("nan.obj"));
    let (code, _, log) = trace(&dir, &scene, "0,0,1,0,0,-1\n", false);
    assert_one_line_error(code, &log, &["nan.obj:2:"]);

    dir.write("empty.obj", "v 0 0 0\n");
    let scene = dir.write("empty.toml", &scene_for("empty.obj"));
    let (code, _, log) = trace(&dir, &scene, "0,0,1,0,0,-1\n", false);
    assert_one_line_error(code, &log, &["empty.obj", "no triangles"]);
}

#[test]
fn degenerate_triangles_are_skipped_with_a_counted_warning() {
    if !has_device() {
        return;
    }
    let dir = Dir::new("degenerate");
    let obj = dir.write(
        "deg.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 2 2 0\nf 1 2 3\nf 1 3 4\nf 1 1 2\n",
    );
    let (code, csv, log) = trace(&dir, &obj, "0.9,0.5,1,0,0,-1\n", false);
    assert_eq!(code, 0, "{log}");
    assert!(
        log.contains("warn") && log.contains('2'),
        "a warning counting the degenerate triangles: {log}"
    );
    assert_eq!(fields(csv.lines().nth(1).unwrap())[2], 0.0);
}

#[test]
fn bad_grid_density_is_a_one_line_error() {
    if !has_device() {
        return;
    }
    let dir = Dir::new("density");
    let obj = dir.write("quad.obj", QUAD);
    let rays = dir.write("rays.csv", "0,0,1,0,0,-1\n");
    let out = dir.path("hits.csv");
    for density in ["0", "-2", "nan"] {
        let (code, _, stderr) = luch(&[
            Path::new("trace"),
            Path::new("--scene"),
            &obj,
            Path::new("--rays"),
            &rays,
            Path::new("-o"),
            &out,
            Path::new(&format!("--grid-density={density}")),
        ]);
        assert_one_line_error(code, &stderr, &["grid density"]);
        assert!(!out.exists());
    }
}
