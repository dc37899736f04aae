//! The kernels' alternative paths render the same frame to the bit, with the same statistics:
//! the three load paths for geometry, grids and the scene's arrays (descriptor-bound storage
//! buffers, uniform texel buffers and buffer device addresses, chosen per array), and per-ray
//! against per-workgroup atomics.

mod common;

use std::path::{Path, PathBuf};

use luch::gpu::{
    GEOMETRY_ARRAYS_ALL, GEOMETRY_ARRAY_CELLS, GEOMETRY_ARRAY_NODES, GEOMETRY_ARRAY_NORMALS,
    GEOMETRY_ARRAY_POSITIONS, GEOMETRY_ARRAY_REFERENCES, GEOMETRY_ARRAY_TRIANGLES,
    SCENE_ARRAY_INSTANCES, SCENE_ARRAY_LIGHTS, SCENE_ARRAY_MATERIALS, SCENE_ARRAY_MESHES,
    SCENE_ARRAY_OBJECTS, TEXEL_QUEUES,
};
use luch::render::{
    array_names, array_paths, ArrayLimits, ArrayPaths, Atomics, Frame, GeometryAccess,
    RenderOptions, Renderer,
};

/// Every scene array's bit.
const SCENE_ARRAYS_ALL: u32 = SCENE_ARRAY_OBJECTS
    | SCENE_ARRAY_MATERIALS
    | SCENE_ARRAY_LIGHTS
    | SCENE_ARRAY_MESHES
    | SCENE_ARRAY_INSTANCES;
use luch::scene::Scene;

/// An octahedron with per-vertex normals and two MTL materials (glass and a red plastic), so
/// every geometry array — positions, normals, triangles, cells, references — is read.
fn write_mesh(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(
        dir.join("gem.mtl"),
        "newmtl glass\nKd 0 0 0\nKs 0.8 0.8 0.8\nNs 200\nd 0.1\nNi 1.5\nillum 7\n\
         newmtl red\nKd 0.8 0.2 0.1\nKs 0.4 0.4 0.4\nNs 30\n",
    )
    .unwrap();
    let mut obj = String::from("mtllib gem.mtl\n");
    let v = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    for p in v {
        obj += &format!(
            "v {} {} {}\nvn {} {} {}\n",
            p[0], p[1], p[2], p[0], p[1], p[2]
        );
    }
    let faces = [
        [1, 3, 5],
        [3, 2, 5],
        [2, 4, 5],
        [4, 1, 5],
        [3, 1, 6],
        [2, 3, 6],
        [4, 2, 6],
        [1, 4, 6],
    ];
    for (i, f) in faces.iter().enumerate() {
        if i == 0 {
            obj += "usemtl glass\n";
        }
        if i == 4 {
            obj += "usemtl red\n";
        }
        obj += &format!("f {0}//{0} {1}//{1} {2}//{2}\n", f[0], f[1], f[2]);
    }
    let path = dir.join("gem.obj");
    std::fs::write(&path, obj).unwrap();
    path
}

/// Two instances of the mesh (one under a non-uniform scale and a rotation), a glass sphere, a
/// lone triangle and a checkered floor, lit by two lights, with filtered shadows.
fn scene() -> Scene {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("geometry_access");
    let mesh = write_mesh(&dir);
    let text = format!(
        r#"
background = [0.2, 0.3, 0.5]
ambient = [0.3, 0.3, 0.3]
[camera]
position = [0.0, 2.0, 7.0]
look_at = [0.0, 0.6, 0.0]
fov = 45.0
width = 96
height = 64
[render]
max_depth = 5
shadows = "filtered"
[[lights]]
position = [-4.0, 6.0, 5.0]
intensity = 0.8
[[lights]]
position = [5.0, 4.0, 2.0]
intensity = 0.5
[materials.floor]
checker = {{ colors = [[0.9, 0.9, 0.9], [0.2, 0.2, 0.2]], size = 1.0 }}
[materials.glass]
diffuse = 0.0
ambient = 0.0
specular = 0.8
shininess = 100.0
reflectivity = 0.1
transmissivity = 0.85
ior = 1.5
[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
material = "floor"
[[objects]]
type = "mesh"
path = "{path}"
translate = [-1.3, 1.0, 0.0]
[[objects]]
type = "mesh"
path = "{path}"
translate = [1.3, 1.2, -0.5]
rotate = {{ axis = [0.3, 1.0, 0.2], degrees = 35.0 }}
scale = [0.8, 1.2, 0.9]
[[objects]]
type = "sphere"
center = [0.0, 0.7, 1.2]
radius = 0.6
material = "glass"
[[objects]]
type = "triangle"
vertices = [[-2.5, 0.0, -2.0], [2.5, 0.0, -2.0], [0.0, 2.5, -2.5]]
"#,
        path = mesh.display()
    );
    Scene::from_toml(&text, &dir.join("scene.toml")).unwrap_or_else(|e| panic!("scene: {e}"))
}

fn render(
    context: &std::sync::Arc<luch::vk::Context>,
    scene: &Scene,
    options: RenderOptions,
) -> (Frame, ArrayPaths) {
    let renderer = Renderer::new(context, scene, options).expect("renderer");
    let frame = renderer.render().expect("render");
    common::assert_no_validation_messages(context);
    let paths = ArrayPaths {
        addressed: renderer.addressed_arrays(),
        texel: renderer.texel_arrays(),
    };
    (frame, paths)
}

/// Frames must agree to the bit: film, pixels and every statistic of every wave.
fn assert_same(a: &Frame, b: &Frame, what: &str) {
    assert!(a.film == b.film, "{what}: film differs");
    assert!(a.rgba8 == b.rgba8, "{what}: pixels differ");
    assert_eq!(
        a.stats.bounces, b.stats.bounces,
        "{what}: bounce statistics differ"
    );
    let per_wave = |f: &Frame| {
        f.stats
            .wave_log
            .iter()
            .map(|w| w.bounces.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(per_wave(a), per_wave(b), "{what}: wave statistics differ");
}

#[test]
fn descriptor_texel_and_address_paths_render_the_same_bits() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = scene();
    let options = |geometry_access| RenderOptions {
        geometry_access,
        ..Default::default()
    };
    let (bound, bound_paths) = render(&context, &scene, options(GeometryAccess::Descriptor));
    let (addressed, addressed_paths) = render(&context, &scene, options(GeometryAccess::Address));
    let (texel, texel_paths) = render(&context, &scene, options(GeometryAccess::Texel));
    let (auto, auto_paths) = render(&context, &scene, options(GeometryAccess::Auto));
    assert_eq!(bound_paths, ArrayPaths::default());
    assert_eq!(
        addressed_paths,
        ArrayPaths {
            addressed: GEOMETRY_ARRAYS_ALL,
            texel: 0
        }
    );
    assert_eq!(
        texel_paths,
        ArrayPaths {
            addressed: 0,
            texel: GEOMETRY_ARRAYS_ALL | SCENE_ARRAYS_ALL | TEXEL_QUEUES
        },
        "every array fits a texel buffer"
    );
    // `auto` reads through texel buffers on a CPU device (lavapipe) and nowhere else.
    let cpu = context.info.device_type == ash::vk::PhysicalDeviceType::CPU;
    let expected = if cpu { texel_paths } else { bound_paths };
    assert_eq!(auto_paths, expected, "auto on {}", context.info.name);
    // The scene is not trivial: its rays hit meshes, refract and cast filtered shadows.
    assert!(bound.stats.rays() > 96 * 64 + 1000 && bound.stats.shadow_rays() > 5000);
    assert!(bound.film.iter().any(|p| p[0] != p[2]));
    assert_same(&bound, &addressed, "address vs descriptor");
    assert_same(&bound, &texel, "texel vs descriptor");
    assert_same(&bound, &auto, "auto vs descriptor");
}

#[test]
fn auto_addresses_exactly_the_arrays_above_the_binding_limit() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = scene();
    let (reference, _) = render(&context, &scene, RenderOptions::default());
    // Array sizes as the renderer reports them, by the debug names of its buffers.
    let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
    let names = [
        "mesh positions",
        "mesh normals",
        "mesh triangles",
        "grid cells",
        "references",
        "tree nodes",
    ];
    let bits = [
        GEOMETRY_ARRAY_POSITIONS,
        GEOMETRY_ARRAY_NORMALS,
        GEOMETRY_ARRAY_TRIANGLES,
        GEOMETRY_ARRAY_CELLS,
        GEOMETRY_ARRAY_REFERENCES,
        GEOMETRY_ARRAY_NODES,
    ];
    let buffers = renderer.buffer_bytes();
    let sizes: Vec<u64> = names
        .iter()
        .map(|n| {
            buffers
                .iter()
                .find(|(b, _)| b == n)
                .unwrap_or_else(|| panic!("no buffer {n}"))
                .1
        })
        .collect();
    drop(renderer);
    // Every limit between two array sizes splits them into a bound and an addressed set; each
    // split renders the same bits as all bound.
    let mut limits: Vec<u64> = sizes.iter().map(|&s| s.saturating_sub(1)).collect();
    limits.sort_unstable();
    limits.dedup();
    let mut seen = Vec::new();
    for limit in limits {
        let options = RenderOptions {
            binding_limit: Some(limit),
            ..Default::default()
        };
        let (frame, paths) = render(&context, &scene, options);
        let got = paths.addressed;
        let expected = sizes
            .iter()
            .zip(bits)
            .filter(|(&s, _)| s > limit)
            .fold(0, |acc, (_, b)| acc | b);
        assert_eq!(got, expected, "binding limit {limit}: addressed arrays");
        assert_same(&reference, &frame, &format!("binding limit {limit}"));
        seen.push(got);
    }
    // Some split mixes bound and addressed arrays.
    assert!(
        seen.iter().any(|&b| b != 0 && b != GEOMETRY_ARRAYS_ALL),
        "splits seen: {seen:?}"
    );
    // A descriptor-only renderer refuses an array above the limit, naming it.
    let refused = Renderer::new(
        &context,
        &scene,
        RenderOptions {
            geometry_access: GeometryAccess::Descriptor,
            binding_limit: Some(0),
            ..Default::default()
        },
    );
    let message = refused.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        message.contains("mesh positions") && message.contains("binding limit"),
        "{message}"
    );
}

#[test]
fn array_paths_follow_access_device_and_limits() {
    // Positions, normals, triangles (16-byte texels), cells (8), references (4), nodes (16);
    // objects, materials, lights, meshes, instances (16).
    let sizes = [100 * 16, 200 * 16, 300 * 16, 50 * 8, 400 * 4, 16];
    let scene = [80, 96, 192, 144, 7_000 * 16];
    let limits = |storage, texels, texel_bytes, prefer_texel| ArrayLimits {
        storage,
        texels,
        texel_bytes,
        prefer_texel,
    };
    let paths = |addressed, texel| Ok(ArrayPaths { addressed, texel });
    // Queues of 1 000 rays: 3 000 texels in the largest view.
    let get = |access, limits| array_paths(access, sizes, scene, 3000, limits);
    let gpu = limits(10_000, 1 << 27, u64::MAX, false);
    let cpu = limits(10_000, 1 << 27, u64::MAX, true);
    let all_texel = paths(0, GEOMETRY_ARRAYS_ALL | SCENE_ARRAYS_ALL | TEXEL_QUEUES);
    assert_eq!(get(GeometryAccess::Auto, gpu), paths(0, 0));
    assert_eq!(get(GeometryAccess::Auto, cpu), all_texel);
    assert_eq!(get(GeometryAccess::Texel, gpu), all_texel);
    assert_eq!(
        get(GeometryAccess::Address, cpu),
        paths(GEOMETRY_ARRAYS_ALL, 0)
    );
    assert_eq!(get(GeometryAccess::Descriptor, cpu), paths(0, 0));
    // The texel limit counts texels, each array's own size: 300 texels hold the triangles
    // (300 of 16 bytes) but not the references (400 of 4 bytes: they are addressed, being
    // larger than 1 000 bytes of storage binding), the mesh instances or the queues.
    assert_eq!(
        get(GeometryAccess::Texel, limits(1000, 300, u64::MAX, false)),
        paths(
            GEOMETRY_ARRAY_REFERENCES,
            GEOMETRY_ARRAYS_ALL & !GEOMETRY_ARRAY_REFERENCES
                | SCENE_ARRAYS_ALL & !SCENE_ARRAY_INSTANCES
        )
    );
    // A binding limit holds for texel buffers too: those above it are addressed.
    assert_eq!(
        get(GeometryAccess::Auto, limits(1600, 1 << 27, 1600, true)),
        paths(
            GEOMETRY_ARRAY_NORMALS | GEOMETRY_ARRAY_TRIANGLES,
            GEOMETRY_ARRAY_POSITIONS
                | GEOMETRY_ARRAY_CELLS
                | GEOMETRY_ARRAY_REFERENCES
                | GEOMETRY_ARRAY_NODES
                | SCENE_ARRAYS_ALL & !SCENE_ARRAY_INSTANCES
                | TEXEL_QUEUES
        )
    );
    // Without texels, the storage limit alone decides; exactly the limit still fits.
    assert_eq!(
        get(GeometryAccess::Auto, limits(3200, 1 << 27, u64::MAX, false)),
        paths(GEOMETRY_ARRAY_TRIANGLES, 0)
    );
    assert_eq!(
        get(GeometryAccess::Auto, limits(4800, 1 << 27, u64::MAX, false)),
        paths(0, 0)
    );
    assert_eq!(
        get(
            GeometryAccess::Descriptor,
            limits(3200, 1 << 27, u64::MAX, true)
        ),
        Err(("mesh triangles", 4800))
    );
    // The profile names them by buffer, the queues last.
    let names = array_names(all_texel.unwrap().texel);
    assert_eq!(names.len(), 12, "{names:?}");
    assert_eq!(names[0], "mesh positions");
    assert_eq!(names[6], "objects");
    assert_eq!(names[11], "queues");
    assert_eq!(array_names(0), Vec::<&str>::new());
    for access in GeometryAccess::ALL {
        assert_eq!(GeometryAccess::parse(access.name()), Some(access));
    }
    assert_eq!(GeometryAccess::parse("bda"), None);
}

#[test]
fn workgroup_atomics_count_and_render_the_same() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = scene();
    for (what, base) in [
        ("default queues", RenderOptions::default()),
        (
            // Queues this small overflow: waves are retraced, and drops must be counted alike.
            "tiny queues",
            RenderOptions {
                wave_size: Some(700),
                ray_capacity: Some(300),
                shadow_capacity: Some(500),
                ..Default::default()
            },
        ),
    ] {
        let (per_ray, _) = render(&context, &scene, base);
        let (per_workgroup, _) = render(
            &context,
            &scene,
            RenderOptions {
                atomics: Atomics::PerWorkgroup,
                ..base
            },
        );
        assert_same(&per_ray, &per_workgroup, what);
        assert_eq!(
            per_ray.stats.retried_waves, per_workgroup.stats.retried_waves,
            "{what}"
        );
        if what == "tiny queues" {
            assert!(per_ray.stats.retried_waves > 0, "tiny queues must overflow");
        }
    }
    for atomics in [Atomics::PerRay, Atomics::PerWorkgroup] {
        assert_eq!(Atomics::parse(atomics.name()), Some(atomics));
    }
}
