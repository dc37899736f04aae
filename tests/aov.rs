//! The AOV kernel variants: per-pixel traversal costs equal, cell for cell and test for test,
//! those of the f32 CPU mirror (src/reference/mirror.rs) on the GPU's own camera
//! rays; ray-tree sizes add up to the frame statistics; and the beauty image is bit for bit the
//! same with and without AOVs.

mod common;

use std::sync::Arc;

use luch::gpu::{AovPixel, RayItem};
use luch::reference::mirror::{scene_closest, ClosestHit, Cost};
use luch::render::geometry;
use luch::render::{Frame, RenderOptions, Renderer};
use luch::scene::Scene;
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
    // No lights and max_depth 0: each pixel's costs are those of its camera ray alone.
    let scene = scene(96, 64, "[render]\nmax_depth = 0");
    check_camera_ray_costs(&context, &scene);
}

/// The same on the showcase scene of every object kind, most of them transformed: the mirror's
/// f32 shape units walk and test as the kernels do.
#[test]
fn camera_ray_costs_of_every_kind_equal_the_cpu_mirror() {
    let Some(context) = common::context() else {
        return;
    };
    let mut scene = Scene::load(std::path::Path::new("scenes/objects.toml")).expect("objects.toml");
    scene.lights.clear();
    scene.render.max_depth = 0;
    (scene.camera.width, scene.camera.height) = (128, 72);
    check_camera_ray_costs(&context, &scene);
}

/// Renders `scene` with AOVs and checks every pixel's cell and test counts, and its depth,
/// against the CPU mirror of its camera ray.
fn check_camera_ray_costs(context: &Arc<Context>, scene: &Scene) {
    let (frame, aov, rays) = render_aov(context, scene);
    assert_eq!(rays.len(), aov.len());
    // The same geometry the renderer uploads (grid density left at its default).
    let geometry = geometry::build(scene, luch::accel::DEFAULT_DENSITY);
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
    // Every kind of object is in view, and the walks did real work.
    assert!(hits > aov.len() / 2, "only {hits} hits");
    assert!(cells > aov.len() as u64 && tests > 2 * aov.len() as u64);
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
    }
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
