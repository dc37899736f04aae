//! Sampling on the GPU: a frame is the same bits for any wave size, tile split and repeated
//! render, for every sampler and filter; its seed alone decides the noise; one grid sample is
//! the pinhole render through pixel centres; and the kernels put samples where the CPU twin
//! (luch::sampling::sample_offset) says. Renders are small (48×27) and run on lavapipe in CI.

mod common;

use luch::render::{CameraBasis, RenderOptions, Renderer};
use luch::sampling::{sample_offset, Filter, Sampler, Sampling};
use luch::scene::Scene;

use common::frames::assert_same_frame as assert_same;

fn whitted(sampling: Sampling) -> Scene {
    common::frames::whitted(48, 27, sampling)
}

#[test]
fn one_grid_sample_is_the_pinhole_render_through_pixel_centres() {
    let Some(context) = common::context() else {
        return;
    };
    let default = common::render(
        &context,
        &whitted(Sampling::default()),
        RenderOptions::default(),
    );
    let explicit = Sampling {
        samples: 1,
        sampler: Sampler::Grid,
        filter: Filter::Box,
        seed: 99,
        ..Sampling::default()
    };
    let scene = whitted(explicit);
    let renderer = Renderer::new(&context, &scene, RenderOptions::default()).unwrap();
    let frame = renderer.render().unwrap();
    assert_same(&default, &frame, "samples 1 grid box vs default sampling");
    assert_eq!(frame.passes, 1);
    // The single sample is the pixel's centre: the camera ray of pixel (x, y) is the pinhole
    // direction through (x + 1/2, y + 1/2), from the camera position.
    let basis = CameraBasis::new(&scene);
    let c = &scene.camera;
    let rays = renderer.camera_rays().unwrap();
    assert_eq!(rays.len(), (c.width * c.height) as usize);
    for (i, ray) in rays.iter().enumerate() {
        let (x, y) = (i as u32 % c.width, i as u32 / c.width);
        let expect = basis.ray_direction(x, y, c.width, c.height);
        let got = glam::Vec3::from(ray.direction);
        assert!(
            (got - expect).length() < 1e-6,
            "pixel ({x}, {y}): direction {got} vs pixel centre {expect}"
        );
        assert_eq!(glam::Vec3::from(ray.origin), c.position, "pixel ({x}, {y})");
    }
    common::assert_no_validation_messages(&context);
}

/// An ambient-lit white quad covering x < `edge_x` on the plane z = −5 seen head-on, black
/// beyond: a pixel's film is the filtered share of its samples left of the edge.
fn edge_scene(edge_x: f32, width: u32, height: u32, sampling: Sampling) -> Scene {
    let mut scene = common::scene(&format!(
        r#"
        ambient = [1, 1, 1]
        background = [0, 0, 0]
        [camera]
        position = [0, 0, 0]
        look_at = [0, 0, -1]
        fov = 40
        width = {width}
        height = {height}
        [materials.white]
        ambient = 1.0
        diffuse = 0.0
        [[objects]]
        type = "triangle"
        vertices = [[{edge_x}, -100, -5], [{edge_x}, 100, -5], [-200, 0, -5]]
        material = "white"
        "#
    ));
    scene.render.sampling = sampling;
    scene
}

/// The image x (pixels from the left edge) of the world point x on the plane z = −5.
fn image_x(scene: &Scene, world_x: f32) -> f32 {
    let basis = CameraBasis::new(scene);
    let w = scene.camera.width as f32;
    ((world_x / 5.0) / basis.tan_half_x + 1.0) * w / 2.0
}

/// With the box filter a pixel is the mean of its own samples, so a pixel cut by a vertical
/// edge shows how many of its samples lie left of it: the kernels' sample positions against
/// the CPU twin's, pixel by pixel down the cut column. Returns the cut column's film.
fn check_edge_column(context: &std::sync::Arc<luch::vk::Context>, sampling: Sampling) -> Vec<f32> {
    let (width, height) = (32, 24);
    // The edge at image x = 16.4: inside column 16, where the grid's strata centres are
    // 16 + 1/6, 16 + 1/2 and 16 + 5/6 (the first one left of it).
    let probe = edge_scene(0.0, width, height, sampling);
    let world_edge = 0.4 * 2.0 / width as f32 * CameraBasis::new(&probe).tan_half_x * 5.0;
    let scene = edge_scene(world_edge, width, height, sampling);
    let edge = image_x(&scene, world_edge);
    assert!((edge - 16.4).abs() < 1e-4, "edge at {edge}");
    let frame = common::render(context, &scene, RenderOptions::default());
    let n = sampling.samples;
    let mut column = Vec::new();
    for y in 0..height {
        let mut left = 0;
        let mut close = false;
        for s in 0..n * n {
            let at = 16.5 + sample_offset(&sampling, [16, y as i32], s)[0];
            left += (at < edge) as u32;
            close |= (at - edge).abs() < 1e-3;
        }
        let got = frame.film[(y * width + 16) as usize][0];
        let expect = left as f32 / (n * n) as f32;
        // Fixed-point film: each sample is stored to 1/65536.
        assert!(
            close || (got - expect).abs() < 1e-4,
            "{} seed {}: pixel (16, {y}) is {got}; the CPU twin puts {left} of {} samples left \
             of the edge ({expect})",
            sampling.sampler.name(),
            sampling.seed,
            n * n
        );
        // The columns either side are wholly lit and wholly dark.
        assert_eq!(frame.film[(y * width + 15) as usize][0], 1.0);
        assert_eq!(frame.film[(y * width + 17) as usize][0], 0.0);
        if sampling.sampler == Sampler::Grid {
            assert_eq!(left, n, "grid: one column of {n} samples left of the edge");
        }
        column.push(got);
    }
    column
}

#[test]
fn kernels_put_samples_where_the_cpu_twin_does() {
    let Some(context) = common::context() else {
        return;
    };
    let grid = Sampling {
        samples: 3,
        sampler: Sampler::Grid,
        filter: Filter::Box,
        seed: 5,
        ..Sampling::default()
    };
    // Grid offsets −1/3, 0, +1/3: a third of every cut pixel is left of the edge.
    for v in check_edge_column(&context, grid) {
        assert!((v - 1.0 / 3.0).abs() < 1e-4, "grid edge pixel {v}");
    }
    // Jittered, under two seeds: each as the twin predicts, and the seed moves the samples.
    let jittered = Sampling {
        sampler: Sampler::Jittered,
        ..grid
    };
    let a = check_edge_column(&context, jittered);
    let b = check_edge_column(
        &context,
        Sampling {
            seed: 6,
            ..jittered
        },
    );
    let changed = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert!(
        changed >= a.len() / 3,
        "seeds 5 and 6 change only {changed} of {} cut pixels",
        a.len()
    );
    common::assert_no_validation_messages(&context);
}
