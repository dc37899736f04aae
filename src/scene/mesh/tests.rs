//! Tests of OBJ/MTL loading: triangulation, normals, materials, and errors at their line.

use std::io::Write;
use std::path::PathBuf;

use super::*;

/// A directory of test files under the system's temp dir, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    /// A directory of this test's own, directly under the system temp dir (tests run in
    /// parallel, so no two share a parent that one of them might remove).
    fn new(test: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("luch-mesh-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, contents).unwrap();
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes `files` (the first is the OBJ) to a fresh directory and loads the OBJ.
fn load_files(test: &str, files: &[(&str, &str)]) -> (Result<Mesh>, Vec<String>, PathBuf) {
    let dir = TempDir::new(test);
    let paths: Vec<_> = files
        .iter()
        .map(|(name, text)| dir.write(name, text))
        .collect();
    let mut warnings = Vec::new();
    let mesh = load(&paths[0], &mut warnings);
    (mesh, warnings, paths[0].clone())
}

fn load_obj(test: &str, obj: &str) -> (Result<Mesh>, Vec<String>, PathBuf) {
    load_files(test, &[("mesh.obj", obj)])
}

/// Asserts that `result` is an `Error::Scene` at `path:line:col` whose message contains
/// `needle`, and that its one-line display starts with the location.
fn assert_scene_error(result: Result<Mesh>, path: &Path, line: usize, col: usize, needle: &str) {
    let error = match result {
        Ok(_) => panic!(
            "{}: expected an error containing {needle:?}",
            path.display()
        ),
        Err(e) => e,
    };
    let shown = error.to_string();
    let Error::Scene {
        path: p,
        line: l,
        col: c,
        msg,
    } = error
    else {
        panic!("expected Error::Scene, got {error:?}");
    };
    assert_eq!(p, path);
    assert_eq!((l, c), (line, col), "{msg}");
    assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
    assert!(!shown.contains('\n'), "{shown}");
    assert!(
        shown.starts_with(&format!("{}:{line}:{col}: ", path.display())),
        "{shown}"
    );
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-6 * b.abs().max(1.0)
}

const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";

#[test]
fn quad_and_pentagon_are_fanned_in_order() {
    let (mesh, warnings, _) = load_obj("quad", &format!("{QUAD}v 0.5 2 0\nf 1 2 3 5 4\n"));
    let mesh = mesh.unwrap();
    assert_eq!(
        mesh.triangles,
        [[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 4], [0, 4, 3]]
    );
    assert_eq!(mesh.positions.len(), 5);
    assert_eq!(mesh.positions[2], Vec3::new(1.0, 1.0, 0.0));
    assert!(mesh.normals.is_empty());
    assert!(mesh.materials.is_empty() && mesh.triangle_materials.is_empty());
    assert_eq!(mesh.degenerate_triangles, 0);
    assert_eq!(mesh.bounds(), (Vec3::ZERO, Vec3::new(1.0, 2.0, 0.0)));
    assert!(warnings.is_empty(), "{warnings:?}");
}

/// A cube of half-size 1 with one (non-unit) `vn` per face.
const CUBE: &str = "\
    v -1 -1 -1\nv 1 -1 -1\nv -1 1 -1\nv 1 1 -1\nv -1 -1 1\nv 1 -1 1\nv -1 1 1\nv 1 1 1\n\
    vn -2 0 0\nvn 3 0 0\nvn 0 -1 0\nvn 0 0.5 0\nvn 0 0 -1\nvn 0 0 7\n\
    f 1//1 5//1 7//1 3//1\nf 2//2 4//2 8//2 6//2\nf 1//3 2//3 6//3 5//3\n\
    f 3//4 7//4 8//4 4//4\nf 1//5 3//5 4//5 2//5\nf 5//6 6//6 8//6 7//6\n";

#[test]
fn cube_normals_are_per_vertex_and_unit() {
    let (mesh, warnings, _) = load_obj("cube", CUBE);
    let mesh = mesh.unwrap();
    assert_eq!(mesh.triangles.len(), 12);
    // Each corner appears once per face it belongs to, with that face's normal.
    assert_eq!(mesh.positions.len(), 24);
    assert_eq!(mesh.normals.len(), 24);
    let axes = [
        Vec3::NEG_X,
        Vec3::X,
        Vec3::NEG_Y,
        Vec3::Y,
        Vec3::NEG_Z,
        Vec3::Z,
    ];
    for (t, triangle) in mesh.triangles.iter().enumerate() {
        for &i in triangle {
            let (p, n) = (mesh.positions[i as usize], mesh.normals[i as usize]);
            assert_eq!(n, axes[t / 2], "triangle {t}");
            assert_eq!(p.dot(n), 1.0, "triangle {t}: {p} is not on the face");
        }
    }
    assert_eq!(mesh.bounds(), (Vec3::splat(-1.0), Vec3::ONE));
    assert!(warnings.is_empty(), "{warnings:?}");
}

#[test]
fn objects_are_joined_in_file_order() {
    let obj = "\
        o first\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n\
        o second\nv 0 0 5\nv 1 0 5\nv 0 1 5\nv 1 1 5\nf 4 5 6\nf 5 7 6\n\
        g third\nf -7 -6 -5\n";
    let mesh = load_obj("objects", obj).0.unwrap();
    assert_eq!(mesh.triangles, [[0, 1, 2], [3, 4, 5], [4, 6, 5], [7, 8, 9]]);
    let z = |t: usize| mesh.triangles[t].map(|i| mesh.positions[i as usize].z);
    assert_eq!(
        [z(0), z(1), z(2), z(3)],
        [[0.0; 3], [5.0; 3], [5.0; 3], [0.0; 3]]
    );
    assert_eq!(
        mesh.positions[mesh.triangles[2][1] as usize],
        Vec3::new(1.0, 1.0, 5.0)
    );
}

#[test]
fn gzip_is_read_directly() {
    let dir = TempDir::new("gzip");
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    encoder.write_all(QUAD.as_bytes()).unwrap();
    let gz = encoder.finish().unwrap();
    let plain = Mesh::load(&dir.write("quad.obj", QUAD)).unwrap();
    // By name, and by content for a compressed file without the `.gz`.
    for name in ["quad.obj.gz", "quad.OBJ.GZ", "packed.obj"] {
        let mesh = Mesh::load(&dir.write(name, &gz)).unwrap();
        assert_eq!(mesh.triangles, plain.triangles, "{name}");
        assert_eq!(mesh.positions, plain.positions, "{name}");
    }

    let bad = dir.write("bad.obj.gz", QUAD);
    assert_scene_error(Mesh::load(&bad), &bad, 1, 1, "not a valid gzip file");
    let truncated = dir.write("truncated.obj.gz", &gz[..gz.len() / 2]);
    assert_scene_error(
        Mesh::load(&truncated),
        &truncated,
        1,
        1,
        "not a valid gzip file",
    );
}

const MATERIALS: &str = "\
    # materials\n\
    newmtl red\nKa 0.2 0.3 0.1\nKd 0.8 0.1 0.1\nKs 0.5 0.4 0.3\nNs 50\nillum 3\n\n\
    newmtl glass\n  Kd 0.1 0.1 0.1\n  Ks 2 2 2\n  Ni 1.5\n  d 0.2\n  Tf 0.9 1 0.9\n  illum 4\n\
    newmtl clear\nillum 7\n\
    newmtl matte\nKd 0.5 # grey\nKs 1 1 1\nillum 1\n\
    newmtl veil\nTr 0.25\nKs 0 0 0\nmap_Kd veil.png\n";

#[test]
fn mtl_maps_onto_phong() {
    let obj = "\
        mtllib mesh.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n\
        f 1 2 3\nusemtl red\nf 1 2 3\nusemtl glass\nf 2 4 3\nusemtl clear\nf 1 2 4\n\
        usemtl\tmatte\nf 1 3 4\nusemtl nosuch\nf 1 2 3\nusemtl veil\nf 2 3 4\n\
        usemtl red\nf 2 4 3\n";
    let (mesh, warnings, _) = load_files("mtl", &[("mesh.obj", obj), ("mesh.mtl", MATERIALS)]);
    let mesh = mesh.unwrap();
    let names = ["red", "glass", "clear", "matte", "veil", "default"];
    assert_eq!(mesh.material_names, names);
    assert_eq!(mesh.triangle_materials, [5, 0, 1, 2, 3, 5, 4, 0]);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("mesh.obj:15: usemtl nosuch"),
        "{warnings:?}"
    );

    let [red, glass, clear, matte, veil, default] = mesh.materials[..] else {
        panic!("{} materials", mesh.materials.len());
    };
    let d = Material::default();
    assert_eq!(default, d);
    assert_eq!((red.ambient, red.diffuse), (0.3, 1.0));
    assert_eq!(red.color, Vec3::new(0.8, 0.1, 0.1));
    assert_eq!(
        (red.specular, red.specular_color),
        (1.0, Vec3::new(0.5, 0.4, 0.3))
    );
    assert_eq!(
        (red.shininess, red.reflectivity, red.transmissivity),
        (50.0, 0.5, 0.0)
    );
    assert_eq!(red.ior, 1.0);

    assert_eq!(
        (glass.ambient, glass.diffuse, glass.color),
        (0.1, 1.0, Vec3::splat(0.1))
    );
    assert_eq!(
        (glass.specular, glass.specular_color),
        (1.0, Vec3::splat(2.0))
    );
    assert_eq!((glass.ior, glass.reflectivity), (1.5, 1.0));
    assert!(close(glass.transmissivity, 0.8), "{}", glass.transmissivity);
    assert_eq!(glass.transmission_color, Vec3::new(0.9, 1.0, 0.9));
    assert_eq!(glass.shininess, d.shininess);

    assert_eq!((clear.diffuse, clear.color), (d.diffuse, d.color));
    assert_eq!(
        (clear.reflectivity, clear.transmissivity, clear.specular),
        (0.5, 0.9, 0.0)
    );

    assert_eq!((matte.diffuse, matte.color), (1.0, Vec3::splat(0.5)));
    assert_eq!((matte.specular, matte.reflectivity), (0.0, 0.0));

    assert_eq!(
        (veil.transmissivity, veil.specular, veil.reflectivity),
        (0.25, 0.0, 0.0)
    );
    assert_eq!(
        (veil.diffuse, veil.color, veil.ambient),
        (d.diffuse, d.color, d.ambient)
    );
}

#[test]
fn mtl_default_and_library_lists() {
    let obj = "mtllib a.mtl b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nusemtl b\nf 1 2 3\n";
    let a = "newmtl default\nKd 0 1 0\n";
    let b = "newmtl b\nKd 0 0 1\n";
    let (mesh, warnings, _) =
        load_files("mtllists", &[("mesh.obj", obj), ("a.mtl", a), ("b.mtl", b)]);
    let mesh = mesh.unwrap();
    // The library's own `default` serves the triangles without `usemtl`.
    assert_eq!(mesh.material_names, ["default", "b"]);
    assert_eq!(mesh.triangle_materials, [0, 1]);
    assert_eq!(mesh.materials[1].color, Vec3::Z);
    assert!(warnings.is_empty(), "{warnings:?}");
}

#[test]
fn usemtl_above_its_mtllib_gets_the_default() {
    let obj = format!("usemtl b\nmtllib b.mtl\n{QUAD}usemtl b\nf 1 2 3\n");
    let b = "newmtl b\nKd 0 0 1\n";
    let (mesh, warnings, _) = load_files("usemtl_order", &[("mesh.obj", &obj), ("b.mtl", b)]);
    let mesh = mesh.unwrap();
    assert_eq!(mesh.material_names, ["b", "default"]);
    assert_eq!(mesh.triangle_materials, [1, 1, 0]);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("mesh.obj:1: usemtl b: only an `mtllib` below"));
}

#[test]
fn missing_mtl_is_a_warning() {
    let obj = format!("mtllib gone.mtl\nusemtl red\n{QUAD}");
    let (mesh, warnings, _) = load_obj("nomtl", &obj);
    let mesh = mesh.unwrap();
    assert!(mesh.materials.is_empty() && mesh.material_names.is_empty());
    assert!(mesh.triangle_materials.is_empty());
    assert_eq!(mesh.triangles.len(), 2);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("gone.mtl"), "{warnings:?}");
}

#[test]
fn bad_mtl_is_an_error_at_its_line() {
    let cases = [
        (
            "newmtl m\nKd 0.5 0.5\n",
            2,
            1,
            "Kd: expected 1 or 3 numbers, got 2",
        ),
        ("newmtl m\nKs\n", 2, 1, "Ks: expected 1 or 3 numbers, got 0"),
        (
            "newmtl m\nKd 1 x 1\n",
            2,
            6,
            "Kd: expected a number, got \"x\"",
        ),
        ("newmtl m\nKd 1 -1 1\n", 2, 6, "Kd: must be >= 0, got -1"),
        (
            "newmtl m\nKa nan 1 1\n",
            2,
            4,
            "Ka: must be a finite number, got NaN",
        ),
        ("newmtl m\n\td 2\n", 2, 4, "d: must be in [0, 1], got 2"),
        ("newmtl m\nNs -1\n", 2, 4, "Ns: must be >= 0, got -1"),
        ("newmtl m\nNi 1 2\n", 2, 1, "Ni: expected 1 number, got 2"),
        (
            "newmtl m\nillum 2.5\n",
            2,
            7,
            "illum: must be an integer from 0 to 10",
        ),
        ("newmtl\n", 1, 1, "newmtl: missing material name"),
    ];
    for (i, (mtl, line, col, needle)) in cases.into_iter().enumerate() {
        let obj = format!("mtllib mesh.mtl\n{QUAD}");
        let dir = TempDir::new(&format!("badmtl{i}"));
        let obj = dir.write("mesh.obj", obj);
        let mtl = dir.write("mesh.mtl", mtl);
        assert_scene_error(Mesh::load(&obj), &mtl, line, col, needle);
    }
}

#[test]
fn mtl_ni_zero_warns() {
    let obj = format!("mtllib m.mtl\nusemtl m\n{QUAD}");
    let (mesh, warnings, _) = load_files(
        "ni",
        &[
            ("mesh.obj", &obj),
            ("m.mtl", "newmtl m\nNi 0\nd -halo 0.5\n"),
        ],
    );
    let mesh = mesh.unwrap();
    assert_eq!(
        (mesh.materials[0].ior, mesh.materials[0].transmissivity),
        (1.0, 0.5)
    );
    assert!(
        warnings.len() == 1 && warnings[0].contains("m.mtl:2"),
        "{warnings:?}"
    );
}

#[test]
fn missing_file_is_an_io_error() {
    let dir = TempDir::new("missing");
    for path in [dir.0.join("nothing.obj"), dir.0.clone()] {
        match Mesh::load(&path) {
            Err(Error::Io { path: p, .. }) => assert_eq!(p, path),
            Err(e) => panic!("expected Error::Io, got {e:?}"),
            Ok(_) => panic!("{} loaded", path.display()),
        }
    }
}

#[test]
fn bad_obj_is_an_error_at_its_line() {
    // `T` stands for three good vertices on lines 1 to 3.
    let cases = [
        (
            "v 0 0 0\nv 1 x 0\n",
            2,
            5,
            "v: expected a number, got \"x\"",
        ),
        ("v 0 0\n", 1, 1, "v: expected 3 numbers, got 2"),
        ("v 0 0 0 1 1\n", 1, 9, "v: expected `v x y z`"),
        ("v 1 2 3 0\n", 1, 9, "v: the weight w is 0"),
        (
            "# c\nv nan 0 0\n",
            2,
            3,
            "v: vertex must be finite, got (NaN, 0, 0)",
        ),
        (
            "v 0 1e39 0\n",
            1,
            5,
            "v: vertex must be finite, got (0, inf, 0)",
        ),
        (
            "v 1 1 1 1e-40\n",
            1,
            3,
            "vertex (divided by w) must be finite",
        ),
        (
            "vn 0 -inf 0\n",
            1,
            6,
            "vn: normal must be finite, got (0, -inf, 0)",
        ),
        ("vn 0 1\n", 1, 1, "vn: expected 3 numbers, got 2"),
        ("vt\n", 1, 1, "vt: expected 2 numbers"),
        (
            "Tf 1 2 4\n",
            4,
            7,
            "f: vertex index 4 is out of range (the file has 3 `v` statements)",
        ),
        (
            "Tf 1 2 3\nf 1 2 99\n",
            5,
            7,
            "f: vertex index 99 is out of range",
        ),
        (
            "Tf 1 0 2\n",
            4,
            5,
            "f: vertex index 0 is invalid (OBJ indices count from 1)",
        ),
        (
            "Tf -4 1 2\n",
            4,
            3,
            "f: relative vertex index -4 reaches before the first `v`",
        ),
        (
            "Tvn 0 0 1\nf 1//0 2//1 3//1\n",
            5,
            3,
            "f: normal index 0 is invalid",
        ),
        (
            "Tvn 0 0 1\nf 1//-5 2//1 3//1\n",
            5,
            3,
            "relative normal index -5",
        ),
        (
            "Tvn 0 0 1\nf 1//9 2//1 3//1\n",
            5,
            3,
            "normal index 9 is out of range (the file has 1",
        ),
        (
            "Tf 1/1 2/1 3/1\n",
            4,
            3,
            "texture coordinate index 1 is out of range (the file has 0",
        ),
        (
            "Tvt 0 0\nf 1/-9223372036854775807 2/1 3/1\n",
            5,
            3,
            "relative texture coordinate",
        ),
        (
            "Tf 1 2\n",
            4,
            1,
            "f: a face needs at least 3 vertices, got 2",
        ),
        ("Tf 1 2 3 # tri\n", 4, 9, "f: expected a vertex reference"),
        ("Tf 1/1/1/1 2 3\n", 4, 3, "f: expected a vertex reference"),
        ("Tf /1 2 3\n", 4, 3, "f: expected a vertex reference"),
        (
            "Tf 1 2 99999999999999999999\n",
            4,
            7,
            "f: expected a vertex reference",
        ),
        ("Tusemtl \n", 4, 1, "usemtl: missing material name"),
        ("", 1, 1, "no triangles"),
        ("T# nothing here\n", 1, 1, "no triangles"),
    ];
    for (i, (obj, line, col, needle)) in cases.into_iter().enumerate() {
        let obj = obj.replacen('T', "v 0 0 0\nv 1 0 0\nv 0 1 0\n", 1);
        let (mesh, _, path) = load_obj(&format!("badobj{i}"), &obj);
        assert_scene_error(mesh, &path, line, col, needle);
    }
}

#[test]
fn one_line_display() {
    let (mesh, _, path) = load_obj("display", "v 0 0 0\nv 1 x 0\n");
    let shown = mesh.err().map(|e| e.to_string());
    let expected = format!("{}:2:5: v: expected a number, got \"x\"", path.display());
    assert_eq!(shown, Some(expected));
}

#[test]
fn degenerate_triangles_are_counted_in_place() {
    let obj = "\
        v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 0 0 0\nv 1e-20 0 0\nv 0 1e-20 0\n\
        f 1 2 4\nf 1 1 4\nf 1 2 3\nf 1 5 4\nf 2 3 4\nf 1 6 7\n";
    let (mesh, warnings, _) = load_obj("degenerate", obj);
    let mesh = mesh.unwrap();
    // Repeated index, collinear, coincident corners; the tiny triangle is fine.
    assert_eq!(mesh.degenerate_triangles, 3);
    assert_eq!(
        mesh.triangles[..5],
        [[0, 1, 2], [0, 0, 2], [0, 1, 3], [0, 4, 2], [1, 3, 2]]
    );
    assert_eq!(mesh.triangles.len(), 6);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("3 of 6 triangles are degenerate"),
        "{warnings:?}"
    );
}

#[test]
fn bad_normals_fall_back_to_face_normals() {
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n";
    let zero = format!("{tri}vn 0 0 1\nvn 0 0 0\nf 1//1 2//1 3//2\n");
    let partial = format!("{tri}vn 0 0 1\nf 1//1 2//1 3//1\nf 2 4 3\n");
    let objects = format!("{tri}vn 0 0 1\no a\nf 1//1 2//1 3//1\no b\nf 2 4 3\n");
    let cases = [
        (zero, "1 vertex normals have zero length"),
        (partial, "3 of 6 vertices have no normal"),
        (objects, "3 of 6 vertices have no normal"),
    ];
    for (i, (obj, needle)) in cases.into_iter().enumerate() {
        let (mesh, warnings, _) = load_obj(&format!("normals{i}"), &obj);
        assert!(mesh.unwrap().normals.is_empty(), "{obj}");
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(
            warnings[0].contains(needle),
            "{warnings:?} lacks {needle:?}"
        );
    }
    let tiny = format!("{tri}vn 1e-30 0 0\nf 1//1 2//1 3//1\n");
    let mesh = load_obj("normals_tiny", &tiny).0.unwrap();
    assert_eq!(mesh.normals, [Vec3::X; 3]);
}

#[test]
fn awkward_but_valid_text_loads() {
    // BOM, CRLF, a Latin-1 comment, tabs, `vt u`, a polyline, points, mixed vertex colours.
    let mut obj = b"\xef\xbb\xbf# caf\xe9\r\nv 0 0 0 1 0 0\r\n".to_vec();
    obj.extend_from_slice(
        b"\tv 1 0 0\r\nv 0 1 0\r\nvt 0.5\r\nl 1 2 3\r\np 1\r\nf\t1/1 2/1 3/1\r\n",
    );
    let dir = TempDir::new("awkward");
    let mesh = Mesh::load(&dir.write("mesh.obj", obj)).unwrap();
    assert_eq!(mesh.triangles, [[0, 1, 2]]);
    assert_eq!(mesh.positions, [Vec3::ZERO, Vec3::X, Vec3::Y]);
}

#[test]
fn bad_tobj_indices_are_caught() {
    let model = |indices: Vec<u32>| tobj::Model {
        mesh: tobj::Mesh {
            positions: vec![0.0; 9],
            indices,
            ..Default::default()
        },
        name: String::new(),
    };
    let path = Path::new("mesh.obj");
    let text = "f 1 2 3\nf 1 2 3 4\n";
    let models = [model(vec![0, 1, 2]), model(vec![0, 1, 2, 2, 1, 3])];
    let error = join(&models, path, text).err().map(|e| e.to_string());
    let expected = "mesh.obj:2:1: triangle 2 refers to vertex 3 of its object, which has 3 \
                    vertices";
    assert_eq!(error.as_deref(), Some(expected));
    let partial = [model(vec![0, 1])];
    assert!(join(&partial, path, text).is_err());
}

/// The Stanford bunny shipped in scenes/meshes (see its README).
#[test]
fn bunny() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes/bunny.obj");
    let mesh = Mesh::load(&path).unwrap();
    assert_eq!(mesh.triangles.len(), 3674);
    assert_eq!(mesh.positions.len(), 1839);
    assert_eq!(mesh.degenerate_triangles, 0);
    assert!(mesh.normals.is_empty() && mesh.materials.is_empty());
    let (lo, hi) = mesh.bounds();
    let expected = (
        Vec3::new(-4.958475, -0.003149, -3.729833),
        Vec3::new(4.94885, 9.654748, 3.810639),
    );
    for (got, want) in [(lo, expected.0), (hi, expected.1)] {
        assert!((got - want).abs().max_element() <= 1e-6, "{got} != {want}");
    }
}
