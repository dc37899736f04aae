//! The AOV kernel variants: per-pixel traversal costs equal, cell for cell, test for test and
//! interval for interval, those of the f32 CPU mirror (src/reference/mirror.rs) on the GPU's own
//! camera and shadow rays; a CSG's sweep takes the leaf crossings the f64 reference says; ray-tree sizes add up
//! to the frame statistics; and the beauty image is bit for bit the same with and without AOVs.

mod common;

use std::path::Path;
use std::sync::Arc;

use glam::{Affine3A, DVec3, Quat, Vec3};
use luch::accel::{AccelChoice, AccelKind};
use luch::gpu::{AovPixel, GpuGrid, RayItem};
use luch::gpu::{SHADOWS_FILTERED, SHADOWS_OPAQUE};
use luch::profile::{Profile, SceneSummary};
use luch::reference::mirror::{scene_closest, shadow_transmittance, ClosestHit, Cost};
use luch::reference::{object_crossings, object_hit};
use luch::render::geometry;
use luch::render::{Frame, RenderOptions, Renderer};
use luch::scene::{Scene, ShadowMode};
use luch::shape::{Csg, Cuboid, Object, Operation, Shape, Sphere};
use luch::vk::Context;

/// A floor, four spheres, two lone triangles and two bunny instances (one rotated and
/// non-uniformly scaled); `extra` adds render settings, lights and materials.
fn scene(width: u32, height: u32, extra: &str) -> Scene {
    common::scene(&format!(
        r#"
        background = [0.2, 0.3, 0.4]
        ambient = [0.5, 0.5, 0.5]
        [camera]
        position = [0, 8, 25]
        look_at = [0, 3, 0]
        fov = 45
        width = {width}
        height = {height}
        [materials.floor]
        checker = {{ colors = [[0.9, 0.9, 0.9], [0.2, 0.2, 0.2]], size = 2 }}
        [materials.red]
        color = [0.8, 0.1, 0.1]
        [materials.glass]
        ambient = 0
        diffuse = 0.1
        reflectivity = 0.1
        transmissivity = 0.8
        transmission_color = [0.9, 0.95, 1.0]
        ior = 1.5
        [materials.mirror]
        ambient = 0.05
        diffuse = 0.1
        reflectivity = 0.8
        {extra}
        [[objects]]
        type = "plane"
        point = [0, 0, 0]
        normal = [0, 1, 0]
        material = "floor"
        [[objects]]
        type = "sphere"
        center = [0, 2, 0]
        radius = 2
        material = "glass"
        [[objects]]
        type = "sphere"
        center = [0, 1, 6]
        radius = 1
        material = "red"
        [[objects]]
        type = "sphere"
        center = [3, 5, -4]
        radius = 1.5
        material = "mirror"
        [[objects]]
        type = "sphere"
        center = [-3, 0.7, 5]
        radius = 0.7
        [[objects]]
        type = "triangle"
        vertices = [[-10, 0, -8], [10, 0, -8], [0, 12, -9]]
        material = "mirror"
        [[objects]]
        type = "triangle"
        vertices = [[2, 6, 2], [5, 7, 3], [3, 9, 1]]
        material = "red"
        [[objects]]
        type = "mesh"
        path = "scenes/meshes/bunny.obj"
        translate = [-7, 0, 0]
        rotate = {{ axis = [0, 1, 0], degrees = 30 }}
        scale = 0.8
        material = "red"
        [[objects]]
        type = "mesh"
        path = "scenes/meshes/bunny.obj"
        translate = [7, 0, -1]
        rotate = {{ axis = [1, 1, 0], degrees = 20 }}
        scale = [1.0, 0.7, 1.2]
        material = "glass"
        "#
    ))
}

const LIGHTS: &str = r#"
        [[lights]]
        position = [-15, 20, 15]
        intensity = 0.7
        [[lights]]
        position = [12, 15, 10]
        intensity = 0.5
"#;

fn aov_options() -> RenderOptions {
    RenderOptions {
        aov: true,
        ..Default::default()
    }
}

/// Renders with AOVs and also returns the GPU's camera rays.
fn render_aov(context: &Arc<Context>, scene: &Scene) -> (Frame, Vec<AovPixel>, Vec<RayItem>) {
    let renderer = Renderer::new(context, scene, aov_options()).expect("renderer");
    let frame = renderer.render().expect("render");
    let rays = renderer.camera_rays().expect("camera rays");
    common::assert_no_validation_messages(context);
    let aov = frame.aov.clone().expect("an AOV render returns AOVs");
    assert_eq!(aov.len(), (frame.width * frame.height) as usize);
    (frame, aov, rays)
}

#[test]
fn camera_ray_costs_equal_the_cpu_mirror() {
    let Some(context) = common::context() else {
        return;
    };
    // No lights and max_depth 0: each pixel's costs are those of its camera ray alone. Through
    // the grid at both levels; the trees are the next test's.
    let mut scene = scene(96, 64, "[render]\nmax_depth = 0");
    scene.render.accel = Some(AccelChoice::both(AccelKind::Grid));
    check_camera_ray_costs(&context, &scene);
}

/// The same through the trees at either level or both: the nodes the walks enter count as
/// cells, and they and the tests equal the mirror's.
#[test]
fn camera_ray_costs_through_trees_equal_the_cpu_mirror() {
    let Some(context) = common::context() else {
        return;
    };
    // Every tree at each level, in three renders.
    for accel in ["bvh", "top:kdtree,mesh:octree", "top:octree,mesh:kdtree"] {
        let mut scene = scene(96, 64, "[render]\nmax_depth = 0");
        scene.render.accel = Some(AccelChoice::parse(accel).expect("accel"));
        eprintln!("accel {accel}");
        check_camera_ray_costs(&context, &scene);
    }
}

/// The same on the showcase scene of every object kind, most of them transformed: the mirror's
/// f32 shape units walk and test as the kernels do, through the grid and through the BVH.
#[test]
fn camera_ray_costs_of_every_kind_equal_the_cpu_mirror() {
    let Some(context) = common::context() else {
        return;
    };
    for accel in AccelKind::ALL {
        let mut scene =
            Scene::load(std::path::Path::new("scenes/objects.toml")).expect("objects.toml");
        scene.lights.clear();
        scene.render.max_depth = 0;
        scene.render.accel = Some(AccelChoice::both(accel));
        (scene.camera.width, scene.camera.height) = (128, 72);
        check_camera_ray_costs(&context, &scene);
    }
}

/// Renders `scene` with AOVs and checks every pixel's cell and test counts, and its depth,
/// against the CPU mirror of its camera ray.
fn check_camera_ray_costs(context: &Arc<Context>, scene: &Scene) {
    let (frame, aov, rays) = render_aov(context, scene);
    assert_eq!(rays.len(), aov.len());
    // The same geometry the renderer uploads (grid density left at its default).
    let geometry = geometry::build(
        scene,
        luch::accel::DEFAULT_DENSITY,
        scene.render.accel.unwrap_or_default(),
    );
    let started = std::time::Instant::now();
    let cpu: Vec<(Option<ClosestHit>, Cost)> = rays
        .iter()
        .map(|r| scene_closest(&geometry, r.origin, r.direction, r.tmax))
        .collect();
    eprintln!(
        "CPU mirror: {} rays in {:.1} ms",
        rays.len(),
        started.elapsed().as_secs_f64() * 1e3
    );
    let mut mismatches = Vec::new();
    let (mut hits, mut exact_depths, mut cells, mut tests) = (0, 0, 0u64, 0u64);
    for (i, ((ray, gpu), (hit, cost))) in rays.iter().zip(&aov).zip(&cpu).enumerate() {
        assert_eq!(ray.pixel as usize, i, "camera rays come row-major");
        let depth_ok = match hit {
            Some(h) => {
                gpu.albedo[3] == 1.0 && (gpu.normal_depth[3] - h.t).abs() <= 1e-4 * h.t.max(1e-3)
            }
            None => gpu.albedo[3] == 0.0,
        };
        let ok = gpu.cells == cost.cells
            && gpu.tests == cost.tests
            && gpu.intervals == 0
            && gpu.rays == 1
            && gpu.shadow_rays == 0
            && depth_ok;
        if !ok {
            mismatches.push((i, *gpu, *cost, *hit, *ray));
        }
        hits += hit.is_some() as usize;
        exact_depths +=
            hit.is_some_and(|h| h.t.to_bits() == gpu.normal_depth[3].to_bits()) as usize;
        cells += cost.cells as u64;
        tests += cost.tests as u64;
    }
    eprintln!(
        "{} pixels, {hits} hits ({exact_depths} at the GPU's depth bit for bit); {cells} cells \
         and {tests} tests in all; {} mismatches",
        aov.len(),
        mismatches.len()
    );
    for (i, gpu, cpu, hit, ray) in mismatches.iter().take(8) {
        eprintln!(
            "pixel {i} ({}, {}): GPU {gpu:?}\n  CPU {cpu:?} {hit:?}\n  ray {ray:?}",
            i % frame.width as usize,
            i / frame.width as usize
        );
    }
    assert!(
        mismatches.is_empty(),
        "{} of {} pixels differ from the CPU mirror (first listed above)",
        mismatches.len(),
        aov.len()
    );
    // Every kind of object is in view, and the walks did real work: more than a cell or node
    // and a test per pixel (a BVH whose leaves hold one object each tests few more).
    assert!(hits > aov.len() / 2, "only {hits} hits");
    assert!(
        cells > aov.len() as u64 && tests > aov.len() as u64,
        "{cells} cells, {tests} tests"
    );
    // The frame's totals (the profile's `costs`) are the CPU mirror's.
    let totals = frame.stats.costs.expect("an AOV frame has cost totals");
    assert_eq!((totals.cells, totals.tests), (cells, tests));
    // The tests by kind (from the bounce statistics) add up to the same total, and every kind
    // in the scene was tested.
    assert_eq!(totals.kind_tests.iter().sum::<u64>(), tests);
    for object in &scene.objects {
        let kind = object.shape.kind();
        assert!(
            totals.kind_tests[kind.code() as usize] > 0,
            "no {} was tested",
            kind.name()
        );
    }
    assert_eq!(totals.rays, aov.len() as u64);
    assert_eq!(totals.shadow_rays, 0);
    // No CSG, no sweep.
    assert_eq!(totals.intervals, 0);
}

/// A floor, a glass CSG — a box minus a nested difference (a ball minus a squashed, lifted ball)
/// and minus the half-space above a plane, turned by its own transform —, a CSG of a blob, a
/// box and a hyperboloid (a quadric, unbounded inside along z), and a lone blob dented by a
/// negative component; two lights, filtered shadows, no
/// secondary rays.
fn csg_blob_scene() -> Scene {
    common::scene(
        r#"
        background = [0.2, 0.3, 0.4]
        ambient = [0.3, 0.3, 0.3]
        [camera]
        position = [0, 4, 9]
        look_at = [0, 1, 0]
        fov = 45
        width = 80
        height = 60
        [render]
        max_depth = 0
        shadows = "filtered"
        [materials.floor]
        color = [0.8, 0.8, 0.8]
        [materials.red]
        color = [0.8, 0.1, 0.1]
        [materials.glass]
        diffuse = 0.2
        transmissivity = 0.7
        transmission_color = [0.9, 0.95, 1.0]
        ior = 1.5
        [[lights]]
        position = [-8, 12, 8]
        intensity = 0.7
        [[lights]]
        position = [6, 9, 4]
        intensity = 0.5
        [[objects]]
        type = "plane"
        point = [0, 0, 0]
        normal = [0, 1, 0]
        material = "floor"
        [[objects]]
        type = "csg"
        operation = "difference"
        material = "glass"
        translate = [-1.6, 1.1, 0]
        rotate = { axis = [0, 1, 0], degrees = 30 }
        children = [
          { type = "box", min = [-1, -1, -1], max = [1, 1, 1] },
          { type = "csg", operation = "difference", material = "red", children = [
            { type = "sphere", center = [0, 0, 0], radius = 1.25 },
            { type = "sphere", center = [0, 0, 0], radius = 1, scale = [1, 0.5, 1], translate = [0, -0.3, 0] },
          ] },
          { type = "plane", point = [0, 0.7, 0], normal = [0, -1, 0] },
        ]
        [[objects]]
        type = "csg"
        operation = "intersection"
        material = "red"
        translate = [1.4, 0, -1.5]
        children = [
          { type = "blob", threshold = 0.4, components = [ { center = [-0.5, 1, 0], radius = 1.2, strength = 1 }, { center = [0.5, 1.2, 0], radius = 1.1, strength = 1 } ] },
          { type = "box", min = [-2, 0.6, -0.4], max = [2, 2.5, 2] },
          { type = "quadric", coefficients = [1, 1, -0.3, 0, 0, 0, 0, -2.2, 0, 0.71], bounds = { min = [-3, -1, -3], max = [3, 3, 3] } },
        ]
        [[objects]]
        type = "blob"
        threshold = 0.5
        material = "glass"
        scale = [1.2, 0.8, 1]
        translate = [1.8, 1, 1.2]
        components = [ { center = [0, 0.6, 0], radius = 1.2, strength = 1.0 }, { center = [0.6, 0.8, 0.4], radius = 0.9, strength = -0.6 }, { center = [-0.7, 0.5, 0], radius = 0.8, strength = 0.7 } ]
        "#,
    )
}

/// With CSGs and blobs in view and in the way of shadow rays: every pixel's cells, tests and
/// intervals — its camera ray's and its shadow rays' — equal the CPU mirror's on the GPU's own
/// camera and shadow rays.
#[test]
fn csg_and_blob_costs_with_shadows_equal_the_cpu_mirror() {
    let Some(context) = common::context() else {
        return;
    };
    // Through the grid; the trees are the next test's.
    let mut scene = csg_blob_scene();
    scene.render.accel = Some(AccelChoice::both(AccelKind::Grid));
    check_csg_and_blob_costs(&context, scene);
}

/// The same through each tree: a BVH meets each CSG and blob once, a kd-tree and an octree in
/// every leaf they overlap.
#[test]
fn csg_and_blob_costs_with_shadows_through_trees_equal_the_cpu_mirror() {
    let Some(context) = common::context() else {
        return;
    };
    for kind in AccelKind::ALL.into_iter().skip(1) {
        eprintln!("accel {}", kind.name());
        let mut scene = csg_blob_scene();
        scene.render.accel = Some(AccelChoice::both(kind));
        check_csg_and_blob_costs(&context, scene);
    }
}

/// A floor and one glass bunny instance, turned and scaled, alone and beside a glass sphere
/// that shades part of it: the scene's one mesh instance is walked before the top level, and
/// the top level of it alone not at all (`SCENE_KINDS_ONE_MESH`). Camera and filtered shadow
/// rays' cells and tests still equal the CPU mirror's, through every kind.
#[test]
fn one_mesh_costs_with_shadows_equal_the_cpu_mirror() {
    let Some(context) = common::context() else {
        return;
    };
    let sphere = r#"
            [[objects]]
            type = "sphere"
            center = [1.6, 2.2, 1.0]
            radius = 0.6
            material = "glass"
    "#;
    for (extra, alone) in [("", true), (sphere, false)] {
        for kind in AccelKind::ALL {
            eprintln!("accel {}, alone {alone}", kind.name());
            let mut scene = common::scene(&format!(
                r#"
                [camera]
                position = [0, 3, 7]
                look_at = [0, 0.8, 0]
                fov = 40
                width = 80
                height = 60
                [render]
                max_depth = 0
                shadows = "filtered"
                [materials.glass]
                diffuse = 0.2
                transmissivity = 0.7
                ior = 1.5
                {LIGHTS}
                [[objects]]
                type = "plane"
                point = [0, -0.5, 0]
                normal = [0, 1, 0]
                [[objects]]
                type = "mesh"
                path = "scenes/meshes/bunny.obj"
                rotate = {{ axis = [0, 1, 0], degrees = 25 }}
                scale = [14, 12, 14]
                translate = [0, -0.9, 0]
                material = "glass"
                {extra}
                "#
            ));
            scene.render.accel = Some(AccelChoice::both(kind));
            let geometry = geometry::build(
                &scene,
                luch::accel::DEFAULT_DENSITY,
                AccelChoice::both(kind),
            );
            assert_eq!(geometry.one_mesh(), Some(1));
            assert_eq!(geometry.top_is_one_mesh(), alone);
            let (totals, shadows, pixels, _) = check_costs_with_shadows(&context, &scene);
            assert!(shadows > pixels / 2, "{shadows} shadow rays");
            let mesh_tests = totals.kind_tests[luch::gpu::OBJECT_MESH as usize];
            assert!(mesh_tests > pixels as u64, "{mesh_tests} triangle tests");
            assert!(totals.cells > pixels as u64, "{} cells", totals.cells);
            let sphere_tests = totals.kind_tests[luch::gpu::OBJECT_SPHERE as usize];
            assert_eq!(sphere_tests > 0, !alone, "{sphere_tests} sphere tests");
        }
    }
}

fn check_csg_and_blob_costs(context: &Arc<Context>, scene: Scene) {
    let (totals, shadows, pixels, shadow_intervals) = check_costs_with_shadows(context, &scene);
    // The CSGs and blobs were tested, and sweeps ran for camera and shadow rays alike.
    for kind in [
        luch::gpu::OBJECT_CSG,
        luch::gpu::OBJECT_BLOB,
        luch::gpu::OBJECT_QUADRIC,
    ] {
        assert!(totals.kind_tests[kind as usize] > 0, "kind {kind} untested");
    }
    assert!(shadows > pixels / 2, "{shadows} shadow rays");
    assert!(
        totals.intervals > shadow_intervals && shadow_intervals > 0,
        "{} intervals, {shadow_intervals} on shadow rays",
        totals.intervals
    );
}

/// Renders `scene` with AOVs in one wave and checks every pixel's cells, tests and intervals
/// (its camera ray's and its shadow rays') against the CPU mirror's on the GPU's own rays, and
/// the frame's totals against their sum. Returns the totals, the shadow rays, the pixels and
/// the intervals on shadow rays.
fn check_costs_with_shadows(
    context: &Arc<Context>,
    scene: &Scene,
) -> (luch::render::CostTotals, usize, usize, u64) {
    let renderer = Renderer::new(context, scene, aov_options()).expect("renderer");
    let frame = renderer.render().expect("render");
    let rays = renderer.camera_rays().expect("camera rays");
    let shadows = renderer.shadow_queue().expect("shadow queue");
    common::assert_no_validation_messages(context);
    let aov = frame.aov.clone().expect("an AOV render returns AOVs");
    assert_eq!(rays.len(), aov.len());
    assert!(
        frame.stats.wave_log.len() == 1 && !frame.stats.wave_log[0].retraced,
        "one wave, so that the shadow queue holds every shadow ray of the frame"
    );
    assert_eq!(shadows.len() as u64, frame.stats.shadow_rays());
    let shadow_mode = match scene.render.shadows {
        ShadowMode::Filtered => SHADOWS_FILTERED,
        ShadowMode::Opaque => SHADOWS_OPAQUE,
    };
    let geometry = geometry::build(
        scene,
        luch::accel::DEFAULT_DENSITY,
        scene.render.accel.unwrap_or_default(),
    );
    let mut cpu: Vec<(Cost, u32)> = rays
        .iter()
        .map(|r| (scene_closest(&geometry, r.origin, r.direction, r.tmax).1, 0))
        .collect();
    for shadow in &shadows {
        let (_, cost) =
            shadow_transmittance(&geometry, shadow_mode, shadow.origin, shadow.to_light);
        let (sum, count) = &mut cpu[shadow.pixel as usize];
        sum.cells += cost.cells;
        sum.tests += cost.tests;
        sum.intervals += cost.intervals;
        *count += 1;
    }
    let mut mismatches = Vec::new();
    let (mut cells, mut tests, mut intervals) = (0u64, 0u64, 0u64);
    let mut shadow_intervals = 0u64;
    for (i, ((ray, gpu), (cost, shadow_rays))) in rays.iter().zip(&aov).zip(&cpu).enumerate() {
        assert_eq!(ray.pixel as usize, i, "camera rays come row-major");
        let ok = gpu.cells == cost.cells
            && gpu.tests == cost.tests
            && gpu.intervals == cost.intervals
            && gpu.rays == 1
            && gpu.shadow_rays == *shadow_rays;
        if !ok {
            mismatches.push((i, *gpu, *cost, *ray));
        }
        cells += cost.cells as u64;
        tests += cost.tests as u64;
        intervals += cost.intervals as u64;
        let camera = scene_closest(&geometry, ray.origin, ray.direction, ray.tmax).1;
        shadow_intervals += (cost.intervals - camera.intervals) as u64;
    }
    eprintln!(
        "{} pixels, {} shadow rays: {cells} cells, {tests} tests and {intervals} intervals \
         ({shadow_intervals} on shadow rays) in all; {} mismatches",
        aov.len(),
        shadows.len(),
        mismatches.len()
    );
    for (i, gpu, cpu, ray) in mismatches.iter().take(8) {
        eprintln!(
            "pixel {i} ({}, {}): GPU {gpu:?}\n  CPU {cpu:?}\n  ray {ray:?}",
            i % frame.width as usize,
            i / frame.width as usize
        );
    }
    assert!(
        mismatches.is_empty(),
        "{} of {} pixels differ from the CPU mirror (first listed above)",
        mismatches.len(),
        aov.len()
    );
    let totals = frame.stats.costs.expect("an AOV frame has cost totals");
    assert_eq!(
        (totals.cells, totals.tests, totals.intervals),
        (cells, tests, intervals)
    );
    (totals, shadows.len(), aov.len(), shadow_intervals)
}

/// A box minus two spheres, one squashed by its transform and one cutting a corner, the whole
/// CSG turned and lifted by its own transform; the only object, so that the top-level grid is
/// one cell and each camera ray sweeps the CSG at most once.
fn csg_scene() -> Scene {
    let mut scene = common::scene(
        r#"
        background = [0.2, 0.3, 0.4]
        [camera]
        position = [2.0, 2.8, 4.5]
        look_at = [0, 0.1, 0]
        fov = 45
        width = 64
        height = 48
        [render]
        max_depth = 0
        [materials.red]
        color = [0.8, 0.1, 0.1]
        [materials.blue]
        color = [0.1, 0.2, 0.8]
        "#,
    );
    let material = |name: &str| {
        scene
            .material_names
            .iter()
            .position(|n| n == name)
            .expect("material") as u32
    };
    let (red, blue) = (material("red"), material("blue"));
    let csg = Csg {
        operation: Operation::Difference,
        children: vec![
            Object::new(
                Shape::Box(Cuboid {
                    min: Vec3::splat(-1.0),
                    max: Vec3::splat(1.0),
                }),
                red,
            ),
            Object {
                shape: Shape::Sphere(Sphere {
                    center: Vec3::ZERO,
                    radius: 0.9,
                }),
                transform: Affine3A::from_scale_rotation_translation(
                    Vec3::new(1.0, 0.6, 1.0),
                    Quat::IDENTITY,
                    Vec3::new(0.0, 1.0, 0.0),
                ),
                material: blue,
                motion: None,
            },
            Object::new(
                Shape::Sphere(Sphere {
                    center: Vec3::new(1.0, -0.2, 1.0),
                    radius: 0.7,
                }),
                blue,
            ),
        ],
    };
    scene.objects.push(Object {
        shape: Shape::Csg(csg),
        transform: Affine3A::from_rotation_translation(
            Quat::from_rotation_y(0.4),
            Vec3::new(0.0, 0.2, 0.0),
        ),
        material: red,
        motion: None,
    });
    scene
}

/// What one camera ray's sweep of a CSG costs, from the f64 reference.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SweepCost {
    /// Sweeps of the CSG: 1 where the ray enters the one-cell grid, else 0.
    sweeps: u32,
    /// Leaf crossings taken.
    intervals: u32,
    /// Passes over the leaves.
    passes: u32,
    /// Leaves tested over all passes: every leaf in the first, and in each later one the
    /// leaves that had a crossing after the cursor in the pass before (the live leaves).
    leaf_tests: u32,
}

/// Relative distance in t below which f32 and f64 may order or find crossings differently.
const AMBIGUOUS: f64 = 1e-4;

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() <= AMBIGUOUS * a.abs().max(b.abs()).max(1e-3)
}

/// The sweep's cost along `o + t·d`, t in (0, tmax), of `object` (a CSG) in a scene whose grid is
/// the one cell `grid`: every leaf crossing with t > 0 in t order up to and including the CSG's
/// first boundary crossing, or all of them where the ray misses the CSG. `None` where f32 could
/// disagree: the ray grazes the grid's box, or two leaf crossings (a grazed sphere, a box's
/// edge, a leaf crossing beside the boundary) lie within [`AMBIGUOUS`] of each other.
fn csg_sweep_cost(
    object: &Object,
    csg: &Csg,
    grid: &GpuGrid,
    o: DVec3,
    d: DVec3,
    tmax: f64,
) -> Option<SweepCost> {
    let (mut t0, mut t1) = (0.0f64, tmax);
    for a in 0..3 {
        let (lo, hi) = (f64::from(grid.min[a]), f64::from(grid.max[a]));
        if d[a] == 0.0 {
            if o[a] < lo || o[a] > hi {
                return Some(SweepCost {
                    sweeps: 0,
                    intervals: 0,
                    passes: 0,
                    leaf_tests: 0,
                });
            }
        } else {
            let (near_t, far_t) = ((lo - o[a]) / d[a], (hi - o[a]) / d[a]);
            t0 = t0.max(near_t.min(far_t));
            t1 = t1.min(near_t.max(far_t));
        }
    }
    if near(t0, t1) {
        return None;
    }
    if t0 > t1 {
        return Some(SweepCost {
            sweeps: 0,
            intervals: 0,
            passes: 0,
            leaf_tests: 0,
        });
    }
    // Each leaf crossing as (t, leaf).
    let mut leaf_t: Vec<(f64, usize)> = csg
        .flatten()
        .into_iter()
        .enumerate()
        .flat_map(|(leaf, flat)| {
            let placed = Object {
                transform: object.transform * flat.object.transform,
                ..flat.object
            };
            object_crossings(&placed, o, d)
                .into_iter()
                .map(move |c| (c.t, leaf))
        })
        .filter(|&(t, _)| t > 0.0 && t < tmax)
        .collect();
    leaf_t.sort_by(|a, b| a.0.total_cmp(&b.0));
    if leaf_t.windows(2).any(|w| near(w[0].0, w[1].0)) {
        return None;
    }
    let hit = object_hit(object, o, d, 0.0, tmax);
    let taken = match hit {
        Some((boundary, _)) => {
            // The boundary is one of the leaf crossings, which lie apart: no other is near it.
            assert_eq!(
                leaf_t.iter().filter(|&&(t, _)| near(t, boundary)).count(),
                1,
                "the boundary at t = {boundary} is one of the leaf crossings {leaf_t:?}"
            );
            leaf_t
                .iter()
                .filter(|&&(t, _)| t < boundary || near(t, boundary))
                .count()
        }
        None => leaf_t.len(),
    };
    let leaves: Vec<usize> = leaf_t.iter().map(|&(_, leaf)| leaf).collect();
    let cursors = sweep_passes(&leaves, taken, hit.is_some());
    // A pass tests the leaves with a crossing after the previous pass's cursor.
    let live_after = |cursor: usize| {
        let mut live: Vec<usize> = leaves[cursor..].to_vec();
        live.sort_unstable();
        live.dedup();
        live.len() as u32
    };
    let leaf_tests =
        csg.flatten().len() as u32 + cursors.windows(2).map(|w| live_after(w[0])).sum::<u32>();
    Some(SweepCost {
        sweeps: 1,
        intervals: taken as u32,
        passes: cursors.len() as u32,
        leaf_tests,
    })
}

/// The passes over the leaves a sweep makes (glsl/common/csg.glsl) to take the first `taken`
/// of the crossings whose leaves are `leaves`, in t order, stopping at the last taken where it
/// `stops` (the boundary): one to start, and one after each crossing taken because it came
/// before the next crossing on the leaf taken before it. Each pass as its cursor: the number
/// of crossings taken before it.
fn sweep_passes(leaves: &[usize], taken: usize, stops: bool) -> Vec<usize> {
    let mut cursors = vec![0];
    let mut from_other_leaf = false;
    for k in 0..taken {
        if stops && k + 1 == taken {
            break;
        }
        if from_other_leaf {
            cursors.push(k + 1);
            from_other_leaf = false;
        } else {
            from_other_leaf = leaves.get(k + 1) != Some(&leaves[k]);
        }
    }
    cursors
}

/// Each camera ray's CSG sweep takes exactly the leaf crossings the f64 reference counts, and
/// tests the leaves in as many passes as the sweep's rule gives on them; the profile's
/// `costs.intervals` is the sum of the `intervals` AOV.
#[test]
fn csg_intervals_are_the_leaf_crossings_of_the_f64_reference() {
    let Some(context) = common::context() else {
        return;
    };
    // Through a one-cell grid, which each ray crosses once.
    let mut scene = csg_scene();
    scene.render.accel = Some(AccelChoice::both(AccelKind::Grid));
    let density = 1.0;
    let options = RenderOptions {
        grid_density: Some(density),
        ..aov_options()
    };
    let renderer = Renderer::new(&context, &scene, options).expect("renderer");
    let frame = renderer.render().expect("render");
    let rays = renderer.camera_rays().expect("camera rays");
    common::assert_no_validation_messages(&context);
    let aov = frame.aov.clone().expect("an AOV render returns AOVs");
    assert_eq!(rays.len(), aov.len());
    let geometry = geometry::build(&scene, density, AccelChoice::both(AccelKind::Grid));
    assert_eq!(
        geometry.stats.top_resolution,
        [1, 1, 1],
        "a one-cell grid, so that each ray sweeps the CSG at most once"
    );
    let object = &scene.objects[0];
    let Shape::Csg(csg) = &object.shape else {
        unreachable!("csg_scene holds one CSG")
    };
    // The sweep's tests: the CSG's own, and one per flattened leaf live in each pass.
    let leaves = csg.flatten().len() as u32;

    let mut mismatches = Vec::new();
    let (mut checked, mut skipped, mut swept, mut hits) = (0, 0, 0, 0usize);
    let (mut most, mut most_passes, mut without_pass, mut dropped) = (0, 0, 0usize, 0usize);
    for (i, (ray, gpu)) in rays.iter().zip(&aov).enumerate() {
        assert_eq!(ray.pixel as usize, i, "camera rays come row-major");
        let o = Vec3::from(ray.origin).as_dvec3();
        let d = Vec3::from(ray.direction).as_dvec3();
        let Some(cost) = csg_sweep_cost(object, csg, &geometry.top_grid, o, d, ray.tmax.into())
        else {
            skipped += 1;
            continue;
        };
        checked += 1;
        swept += cost.sweeps as usize;
        hits += (gpu.albedo[3] > 0.0) as usize;
        most = most.max(cost.intervals);
        most_passes = most_passes.max(cost.passes);
        without_pass += (cost.intervals > cost.passes) as usize;
        dropped += (cost.leaf_tests < leaves * cost.passes) as usize;
        let ok = gpu.intervals == cost.intervals
            && gpu.tests == cost.sweeps + cost.leaf_tests
            && gpu.cells == cost.sweeps
            && gpu.rays == 1
            && gpu.shadow_rays == 0;
        if !ok {
            mismatches.push((i, *gpu, cost, *ray));
        }
    }
    eprintln!(
        "{checked} pixels checked ({skipped} too close to call), {swept} swept the CSG, {hits} \
         hit it, at most {most} intervals; {} mismatches",
        mismatches.len()
    );
    for (i, gpu, cost, ray) in mismatches.iter().take(8) {
        eprintln!(
            "pixel {i} ({}, {}): GPU {gpu:?}\n  f64 {cost:?}\n  ray {ray:?}",
            i % frame.width as usize,
            i / frame.width as usize
        );
    }
    assert!(
        mismatches.is_empty(),
        "{} of {checked} pixels differ from the f64 reference (first listed above)",
        mismatches.len()
    );
    // The check covers the picture, with the CSG in view, rays that sweep it and miss, and
    // rays that take four crossings (through a sphere, into the box within it and out again).
    assert!(skipped * 20 < aov.len(), "{skipped} pixels skipped");
    assert!(
        hits * 8 > aov.len() && swept > hits,
        "{swept} swept, {hits} hits"
    );
    assert!(most >= 4, "at most {most} intervals on any ray");
    // ... and sweeps that pass over the leaves again, and that take a leaf's next crossing
    // without a pass.
    assert!(most_passes >= 2, "at most {most_passes} passes on any ray");
    assert!(without_pass > 0, "every crossing taken after a pass");
    // ... and later passes that skip a leaf with no crossing left.
    assert!(dropped > 0, "no later pass skipped a leaf");

    // The frame's totals and the profile's costs are the AOV's sums.
    let intervals: u64 = aov.iter().map(|p| p.intervals as u64).sum();
    let totals = frame.stats.costs.expect("an AOV frame has cost totals");
    assert_eq!(totals.intervals, intervals);
    let mut profile = Profile::new(
        &context.info,
        &SceneSummary::new(&scene, Path::new("csg.toml")),
        &renderer,
    );
    profile.add_frame(&frame.stats);
    let costs = profile.schema().frames[0]
        .costs
        .clone()
        .expect("a profile with AOVs has costs");
    assert_eq!(costs.intervals, intervals);
    assert_eq!(
        costs.intervals_per_ray,
        intervals as f64 / (frame.stats.rays() + frame.stats.shadow_rays()) as f64
    );
    assert!(intervals > aov.len() as u64 / 4);
}

#[test]
fn ray_tree_sizes_add_up_to_the_frame_statistics() {
    let Some(context) = common::context() else {
        return;
    };
    let lit = scene(80, 60, &format!("[render]\nmax_depth = 4\n{LIGHTS}"));
    let dark = scene(80, 60, "[render]\nmax_depth = 4");
    let (frame, aov, _) = render_aov(&context, &lit);
    let (dark_frame, dark_aov, _) = render_aov(&context, &dark);
    let rays: u64 = aov.iter().map(|p| p.rays as u64).sum();
    let shadow_rays: u64 = aov.iter().map(|p| p.shadow_rays as u64).sum();
    eprintln!(
        "{} pixels: {rays} rays, {shadow_rays} shadow rays; per bounce {:?}",
        aov.len(),
        frame
            .stats
            .bounces
            .iter()
            .map(|b| b.rays)
            .collect::<Vec<_>>()
    );
    assert_eq!(rays, frame.stats.rays());
    assert_eq!(shadow_rays, frame.stats.shadow_rays());
    let totals = frame.stats.costs.expect("an AOV frame has cost totals");
    assert_eq!((totals.rays, totals.shadow_rays), (rays, shadow_rays));
    assert!(
        rays > aov.len() as u64,
        "mirrors and glass should add secondary rays"
    );
    assert!(shadow_rays > aov.len() as u64);
    assert!(frame.stats.bounces.len() > 3 && frame.stats.bounces[3].rays > 0);
    assert_eq!(
        dark_aov.iter().map(|p| p.rays as u64).sum::<u64>(),
        dark_frame.stats.rays()
    );
    assert_eq!(dark_frame.stats.shadow_rays(), 0);
    for (i, (p, d)) in aov.iter().zip(&dark_aov).enumerate() {
        assert!(p.rays >= 1, "pixel {i}: {p:?}");
        // Lights add shadow rays, never change the tree of rays itself.
        assert_eq!(p.rays, d.rays, "pixel {i}: lit {p:?}, unlit {d:?}");
        assert_eq!(d.shadow_rays, 0, "pixel {i}: {d:?}");
        assert!(
            p.cells >= d.cells && p.tests >= d.tests,
            "pixel {i}: lit {p:?}, unlit {d:?}"
        );
        // No CSG in the scene: neither rays nor shadow rays sweep one.
        assert_eq!((p.intervals, d.intervals), (0, 0), "pixel {i}");
    }
    assert_eq!(totals.intervals, 0);
}

#[test]
fn aovs_leave_the_beauty_image_unchanged() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = scene(80, 60, &format!("[render]\nmax_depth = 4\n{LIGHTS}"));
    let plain = common::render(&context, &scene, RenderOptions::default());
    let with_aov = common::render(&context, &scene, aov_options());
    assert!(plain.aov.is_none() && plain.stats.costs.is_none());
    assert!(with_aov.aov.is_some());
    let differ = plain
        .film
        .iter()
        .zip(&with_aov.film)
        .filter(|(a, b)| a.map(f32::to_bits) != b.map(f32::to_bits))
        .count();
    assert_eq!(differ, 0, "{differ} film pixels differ with AOVs on");
    assert!(
        plain.rgba8 == with_aov.rgba8,
        "8-bit pixels differ with AOVs on"
    );
    assert_eq!(plain.stats.rays(), with_aov.stats.rays());
    assert_eq!(plain.stats.shadow_rays(), with_aov.stats.shadow_rays());
}
