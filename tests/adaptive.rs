//! Adaptive supersampling on the GPU: the samples each level adds are exactly the lattice points
//! of the squares that split (counted at both extremes of the threshold); a pixel
//! that never splits is (mean of its corners + centre) / 2, against an f64 trace of those five
//! rays; the result is the same bits for any tile split and wave size; and on a scene of large
//! flat areas it costs far fewer rays than the 3×3 grid for the same picture.

mod common;

use glam::DVec3;
use luch::render::{CameraBasis, Frame, RenderOptions};
use luch::sampling::{Sampler, Sampling};
use luch::scene::Scene;

/// A diffuse floor filling the view, lit by a point light close above it: the shading varies
/// everywhere, so a threshold of 0 splits every square.
const FLOOR: &str = r#"
background = [0.1, 0.2, 0.4]
[camera]
position = [0.0, 3.0, 3.0]
look_at = [0.0, 0.0, 0.0]
fov = 40
width = 24
height = 16
[render]
max_depth = 0
[[lights]]
position = [0.5, 1.2, 1.0]
attenuation = [0.2, 0.3, 0.1]
[materials.floor]
color = [0.8, 0.8, 0.7]
[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
material = "floor"
"#;

/// A sphere on a lit floor, under the sky.
const LIT_FLOOR: &str = r#"
background = [0.1, 0.2, 0.4]
ambient = [0.1, 0.1, 0.1]
[camera]
position = [0.0, 1.5, 6.0]
look_at = [0.0, 0.5, 0.0]
fov = 40
width = 24
height = 16
[render]
max_depth = 1
[[lights]]
position = [0.5, 1.2, 1.0]
attenuation = [0.2, 0.3, 0.1]
[materials.floor]
color = [0.8, 0.8, 0.7]
[materials.ball]
color = [0.9, 0.3, 0.2]
specular = 0.4
shininess = 20
[[objects]]
type = "plane"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
material = "floor"
[[objects]]
type = "sphere"
center = [0.0, 0.6, 0.0]
radius = 0.6
material = "ball"
"#;

/// A flat-lit disc (a sphere lit by ambient light only) on a flat background: three colours in
/// all, so only the pixels its silhouette crosses differ.
const FLAT_DISC: &str = r#"
background = [0.2, 0.3, 0.5]
ambient = [1.0, 1.0, 1.0]
[camera]
position = [0.0, 0.0, 10.0]
look_at = [0.0, 0.0, 0.0]
fov = 30
width = 96
height = 64
[render]
max_depth = 0
[materials.flat]
color = [0.9, 0.8, 0.1]
ambient = 1.0
diffuse = 0.0
[[objects]]
type = "sphere"
center = [0.3, -0.2, 0.0]
radius = 1.3
material = "flat"
"#;

fn adaptive(text: &str, threshold: f32, depth: u32) -> Scene {
    let mut scene = common::scene(text);
    scene.render.sampling = Sampling {
        sampler: Sampler::Adaptive,
        aa_threshold: threshold,
        aa_depth: depth,
        ..Sampling::default()
    };
    scene
}

fn camera_rays(frame: &Frame) -> u64 {
    frame.stats.bounces[0].rays as u64
}

#[test]
fn each_level_adds_exactly_the_points_of_the_squares_that_split() {
    let Some(context) = common::context() else {
        return;
    };
    for depth in 1..=3u32 {
        // Never split: the centres, and the image's pixel corners once each.
        let scene = adaptive(FLOOR, 1e9, depth);
        let (w, h) = (scene.camera.width as u64, scene.camera.height as u64);
        let corners = (w + 1) * (h + 1);
        let frame = common::render(&context, &scene, RenderOptions::default());
        assert_eq!(frame.passes, depth + 1);
        assert_eq!(
            camera_rays(&frame),
            w * h + corners,
            "depth {depth}, no split"
        );
        // Split everywhere: per pixel every point of its (2^D + 1)² lattice (the centres of the
        // squares above level D are lattice points too) but its corners.
        let frame = common::render(
            &context,
            &adaptive(FLOOR, 0.0, depth),
            RenderOptions::default(),
        );
        let side = (1u64 << depth) + 1;
        let expected = w * h * (side * side - 4) + corners;
        assert_eq!(
            camera_rays(&frame),
            expected,
            "depth {depth}, every square split"
        );
    }
}

/// The f64 colour of the camera ray through image point (fx, fy) of FLAT_DISC: the disc's
/// colour or the background; `None` when the ray passes within `margin` of the silhouette.
fn flat_disc_colour(scene: &Scene, fx: f64, fy: f64, margin: f64) -> Option<DVec3> {
    let basis = CameraBasis::new(scene);
    let c = &scene.camera;
    let sx = (2.0 * fx / c.width as f64 - 1.0) * basis.tan_half_x as f64;
    let sy = (1.0 - 2.0 * fy / c.height as f64) * basis.tan_half_y as f64;
    let d = (basis.forward.as_dvec3() + sx * basis.right.as_dvec3() + sy * basis.up.as_dvec3())
        .normalize();
    let o = c.position.as_dvec3();
    let centre = DVec3::new(0.3, -0.2, 0.0);
    // Distance from the sphere's centre to the ray's line, against the radius.
    let to = centre - o;
    let miss = (to - d * to.dot(d)).length() - 1.3;
    if miss.abs() < margin {
        return None;
    }
    Some(if miss < 0.0 {
        DVec3::new(0.9, 0.8, 0.1)
    } else {
        DVec3::new(0.2, 0.3, 0.5)
    })
}

#[test]
fn a_pixel_that_does_not_split_averages_its_corners_and_its_centre() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = adaptive(FLAT_DISC, 1e9, 3);
    let frame = common::render(&context, &scene, RenderOptions::default());
    let mut checked = 0;
    for y in 0..frame.height {
        for x in 0..frame.width {
            let at =
                |dx: f64, dy: f64| flat_disc_colour(&scene, x as f64 + dx, y as f64 + dy, 1e-4);
            let samples = [
                at(0.0, 0.0),
                at(1.0, 0.0),
                at(0.0, 1.0),
                at(1.0, 1.0),
                at(0.5, 0.5),
            ];
            let Some(s) = samples.into_iter().collect::<Option<Vec<_>>>() else {
                continue;
            };
            let expect = 0.5 * ((s[0] + s[1] + s[2] + s[3]) * 0.25 + s[4]);
            let got = DVec3::from(frame.film[(y * frame.width + x) as usize].map(f64::from));
            assert!(
                (got - expect).abs().max_element() < 1e-4,
                "pixel ({x}, {y}): {got} vs (corners / 4 + centre) / 2 = {expect}"
            );
            checked += 1;
        }
    }
    assert!(
        checked > 6000,
        "only {checked} pixels away from the silhouette"
    );
}

#[test]
fn adaptive_frames_are_the_same_bits_for_any_tile_split_and_wave_size() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = adaptive(LIT_FLOOR, 0.02, 3);
    let whole = common::render(&context, &scene, RenderOptions::default());
    for (tile_size, wave_size) in [(Some(5), None), (Some(7), Some(37)), (None, Some(11))] {
        let options = RenderOptions {
            tile_size,
            wave_size,
            ..RenderOptions::default()
        };
        let split = common::render(&context, &scene, options);
        let bits =
            |f: &Frame| -> Vec<u32> { f.film.iter().flatten().map(|v| v.to_bits()).collect() };
        assert!(
            bits(&whole) == bits(&split) && whole.rgba8 == split.rgba8,
            "tiles {tile_size:?}, waves {wave_size:?}: the frame differs from one tile's"
        );
        // Tiles trace their border corners each, so only the samples may differ in number.
        assert!(camera_rays(&split) >= camera_rays(&whole));
    }
}

#[test]
fn on_flat_areas_adaptive_costs_far_less_than_the_grid_for_the_same_picture() {
    let Some(context) = common::context() else {
        return;
    };
    let adaptive_frame = common::render(
        &context,
        &adaptive(FLAT_DISC, 0.1, 3),
        RenderOptions::default(),
    );
    let mut grid = common::scene(FLAT_DISC);
    grid.render.sampling.samples = 3;
    let grid_frame = common::render(&context, &grid, RenderOptions::default());
    let (a, g) = (camera_rays(&adaptive_frame), camera_rays(&grid_frame));
    assert!(
        (a as f64) < 0.5 * g as f64,
        "adaptive traced {a} camera rays, the 3x3 grid {g}"
    );
    // The same picture: each pixel's disc coverage within the two samplers' resolution.
    let pixels = adaptive_frame.film.len();
    let mut close = 0;
    let mut total_diff = 0.0;
    for (p, q) in adaptive_frame.film.iter().zip(&grid_frame.film) {
        let d = (0..3).map(|c| (p[c] - q[c]).abs()).fold(0.0f32, f32::max);
        total_diff += d as f64;
        if d <= 2.0 / 255.0 {
            close += 1;
        }
    }
    let share = close as f64 / pixels as f64;
    let mean = total_diff / pixels as f64;
    assert!(share > 0.95, "{share} of pixels within 2/255 of the grid's");
    assert!(mean < 1.5 / 255.0, "mean difference {mean}");
}
