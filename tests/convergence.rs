//! Convergence against an exact image: a flat-lit sphere on the view axis, whose silhouette is a
//! disc of known radius on the image plane, so every pixel's exact value is its area covered by
//! the disc (computed here in f64). The random sampler's error falls as 1/√spp, and the
//! jittered sampler's faster (edges: spp^−3/4, Mitchell 1987).

mod common;

use luch::render::{Flow, Frame, RenderOptions, Renderer};
use luch::sampling::{Sampler, Sampling};
use luch::scene::Scene;

const SIZE: u32 = 64;
const FOV_DEGREES: f64 = 40.0;
const DISTANCE: f64 = 5.0;
const RADIUS: f64 = 1.5;

fn scene(sampling: Sampling) -> Scene {
    let mut scene = common::scene(&format!(
        r#"
        ambient = [1, 1, 1]
        [camera]
        position = [0, 0, {DISTANCE}]
        look_at = [0, 0, 0]
        fov = {FOV_DEGREES}
        width = {SIZE}
        height = {SIZE}
        [materials.flat]
        ambient = 1.0
        diffuse = 0.0
        [[objects]]
        type = "sphere"
        center = [0, 0, 0]
        radius = {RADIUS}
        material = "flat"
        "#
    ));
    scene.render.sampling = sampling;
    scene
}

/// The share of pixel (x, y) inside the silhouette: a sphere of radius r at distance D subtends
/// asin(r/D), a disc of radius tan(asin(r/D)) on the image plane at distance 1, centred.
fn exact_image() -> Vec<f64> {
    let tan_half = (FOV_DEGREES / 2.0).to_radians().tan();
    let radius = (RADIUS / DISTANCE).asin().tan() * SIZE as f64 / (2.0 * tan_half);
    let centre = SIZE as f64 / 2.0;
    let steps = 2000;
    let mut out = Vec::with_capacity((SIZE * SIZE) as usize);
    for y in 0..SIZE {
        for x in 0..SIZE {
            // ∫ over the pixel's width of the disc's chord within the pixel's height.
            let (y0, y1) = (y as f64 - centre, y as f64 + 1.0 - centre);
            let mut area = 0.0;
            for i in 0..steps {
                let u = x as f64 + (i as f64 + 0.5) / steps as f64 - centre;
                let h2 = radius * radius - u * u;
                if h2 > 0.0 {
                    let h = h2.sqrt();
                    area += (y1.min(h) - y0.max(-h)).max(0.0);
                }
            }
            out.push(area / steps as f64);
        }
    }
    out
}

/// RMS error over the pixels the silhouette's edge crosses (the others are exact).
fn edge_rmse(frame: &Frame, exact: &[f64]) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    for (px, &c) in frame.film.iter().zip(exact) {
        if c > 1e-9 && c < 1.0 - 1e-9 {
            sum += (px[0] as f64 - c).powi(2);
            n += 1;
        }
    }
    (sum / n as f64).sqrt()
}

/// Σ c(1 − c) / edge pixels: the random sampler's error variance times spp.
fn coverage_variance(exact: &[f64]) -> f64 {
    let edge: Vec<f64> = exact
        .iter()
        .copied()
        .filter(|&c| c > 1e-9 && c < 1.0 - 1e-9)
        .collect();
    edge.iter().map(|c| c * (1.0 - c)).sum::<f64>() / edge.len() as f64
}

#[test]
fn random_sampling_error_halves_as_samples_quadruple() {
    let Some(context) = common::context() else {
        return;
    };
    let exact = exact_image();
    // A random sample's position does not depend on N, so the first k passes of one 8×8
    // render are a k-sample random render.
    let scene = scene(Sampling {
        samples: 8,
        sampler: Sampler::Random,
        seed: 3,
        ..Sampling::default()
    });
    let renderer = Renderer::new(&context, &scene, RenderOptions::default()).unwrap();
    let mut rmse = Vec::new();
    for spp in [4, 16, 64] {
        let frame = renderer
            .render_with(&mut |p| {
                if p.passes_done == spp {
                    Flow::Stop
                } else {
                    Flow::Continue
                }
            })
            .unwrap();
        assert_eq!(frame.passes, spp);
        // The disc's inside is exact: the flat sphere is 1.
        assert_eq!(frame.film[(SIZE / 2 * SIZE + SIZE / 2) as usize], [1.0; 3]);
        let e = edge_rmse(&frame, &exact);
        // Expected RMSE of a k-sample mean of a pixel covered c: √(c(1 − c)/k).
        let expected = (coverage_variance(&exact) / spp as f64).sqrt();
        eprintln!("random {spp} spp: edge RMSE {e:.5}, expected {expected:.5}");
        assert!(
            (e / expected - 1.0).abs() < 0.15,
            "random {spp} spp: edge RMSE {e} against √(c(1−c)/spp) = {expected}"
        );
        rmse.push(e);
    }
    for w in rmse.windows(2) {
        let ratio = w[1] / w[0];
        assert!(
            (0.35..=0.65).contains(&ratio),
            "random: RMSE {} → {} at 4× the samples, ratio {ratio}",
            w[0],
            w[1]
        );
    }
    common::assert_no_validation_messages(&context);
}

#[test]
fn jittered_sampling_converges_faster_than_random() {
    let Some(context) = common::context() else {
        return;
    };
    let exact = exact_image();
    let mut rmse = Vec::new();
    for n in [2, 4, 8] {
        let frame = common::render(
            &context,
            &scene(Sampling {
                samples: n,
                sampler: Sampler::Jittered,
                seed: 3,
                ..Sampling::default()
            }),
            RenderOptions::default(),
        );
        let e = edge_rmse(&frame, &exact);
        let random = (coverage_variance(&exact) / (n * n) as f64).sqrt();
        eprintln!(
            "jittered {} spp: edge RMSE {e:.5} (random's expected {random:.5})",
            n * n
        );
        assert!(
            e < random,
            "jittered {} spp: RMSE {e}, random's {random}",
            n * n
        );
        rmse.push(e);
    }
    for w in rmse.windows(2) {
        let ratio = w[1] / w[0];
        assert!(
            ratio <= 0.6,
            "jittered: RMSE {} → {} at 4× the samples, ratio {ratio}",
            w[0],
            w[1]
        );
    }
}
