//! Reconstruction filters on the GPU: the normalised sum Σ w·L / Σ w gives back a constant
//! image exactly, whatever the filter (Mitchell's negative lobes included); and across a
//! straight edge each filter makes the profile its weights predict: sample by sample as the CPU
//! twin (luch::sampling::filter_1d) weighs the grid's samples, and, within the grid's quadrature
//! error, the filter's cumulative integral, whose width grows in proportion to the radius.

mod common;

use luch::gpu::FILM_FIXED_SCALE;
use luch::render::{CameraBasis, RenderOptions};
use luch::sampling::{filter_1d, sample_offset, Filter, Sampler, Sampling};
use luch::scene::Scene;

const WIDTH: u32 = 48;
const HEIGHT: u32 = 32;
const BACKGROUND: [f32; 3] = [0.3, 0.55, 0.8];
/// Image x of the edge: inside column 24, halfway between two of the 4×4 grid's strata centres
/// (24 + 1/8, 24 + 3/8), so the samples lit are those of the filter's integral up to the edge.
const EDGE: f64 = 24.25;
/// Rows 0..FLAT_ROWS see only background (the edge's quad begins at row 16, more than the
/// largest radius tested, 3, below their centres).
const FLAT_ROWS: u32 = 12;
/// The row whose profile is measured.
const EDGE_ROW: u32 = 28;

/// An ambient-lit white quad below the image's middle row and left of x = EDGE, on the plane
/// z = −5 seen head-on; background above and to the right.
fn scene(sampling: Sampling) -> Scene {
    let text = |edge_x: f64| {
        format!(
            r#"
            ambient = [1, 1, 1]
            background = {BACKGROUND:?}
            [camera]
            position = [0, 0, 0]
            look_at = [0, 0, -1]
            fov = 40
            width = {WIDTH}
            height = {HEIGHT}
            [materials.white]
            ambient = 1.0
            diffuse = 0.0
            [[objects]]
            type = "triangle"
            vertices = [[{edge_x}, 0, -5], [{edge_x}, -100, -5], [-200, 0, -5]]
            material = "white"
            "#
        )
    };
    let probe = common::scene(&text(0.0));
    let tan_x = CameraBasis::new(&probe).tan_half_x as f64;
    let edge_x = (2.0 * EDGE / WIDTH as f64 - 1.0) * tan_x * 5.0;
    let mut scene = common::scene(&text(edge_x));
    scene.render.sampling = sampling;
    scene
}

/// The film the grid's samples give pixel column `c` of an edge row: Σ w·[x < EDGE] / Σ w over
/// every sample in reach, weighted by the CPU twin of the filter (the rows factor out).
fn twin_profile(sampling: &Sampling, c: i32) -> f64 {
    let (mut lit, mut total) = (0.0f64, 0.0f64);
    for q in c - 10..=c + 10 {
        for s in 0..sampling.samples {
            let x = q as f32 + 0.5 + sample_offset(sampling, [q, 0], s)[0];
            let w = filter_1d(sampling.filter, x - (c as f32 + 0.5), sampling.radius()) as f64;
            total += w;
            if (x as f64) < EDGE {
                lit += w;
            }
        }
    }
    lit / total
}

/// The filter's normalised cumulative integral ∫_{−r}^{t} f / ∫ f (midpoint rule, f64).
fn cdf(filter: Filter, r: f32, t: f64) -> f64 {
    let n = 20_000;
    let h = 2.0 * r as f64 / n as f64;
    let (mut below, mut total) = (0.0, 0.0);
    for i in 0..n {
        let x = -(r as f64) + (i as f64 + 0.5) * h;
        let w = filter_1d(filter, x as f32, r) as f64;
        total += w;
        if x < t {
            below += w;
        }
    }
    below / total
}

/// A width of an edge profile sampled at pixel centres: Σ p·(1 − p), which for a profile
/// F(EDGE − x) grows as the filter's radius.
fn spread(profile: impl Iterator<Item = f64>) -> f64 {
    profile.map(|p| p * (1.0 - p)).sum()
}

/// Renders with 4×4 grid samples and checks the flat rows and the edge row; returns the
/// measured and the integral-predicted spread of the edge.
fn check(context: &std::sync::Arc<luch::vk::Context>, filter: Filter, radius: f32) -> (f64, f64) {
    let sampling = Sampling {
        samples: 4,
        sampler: Sampler::Grid,
        filter,
        filter_radius: Some(radius),
        ..Sampling::default()
    };
    let frame = common::render(context, &scene(sampling), RenderOptions::default());
    let what = format!("{} radius {radius}", filter.name());
    // Misses add the background quantised to the fixed-point film's 1/65536.
    let scale = FILM_FIXED_SCALE as f32;
    let flat = BACKGROUND.map(|b| (b * scale + 0.5).floor() / scale);
    for y in 0..FLAT_ROWS {
        for x in 0..WIDTH {
            let got = frame.film[(y * WIDTH + x) as usize];
            for ch in 0..3 {
                assert!(
                    (got[ch] - flat[ch]).abs() <= 1e-6,
                    "{what}: flat pixel ({x}, {y}) is {got:?}, background {flat:?}"
                );
            }
        }
    }
    let row = &frame.film[(EDGE_ROW * WIDTH) as usize..][..WIDTH as usize];
    let mut worst_twin = 0.0f64;
    let mut worst_cdf = 0.0f64;
    // The quad is white and the background blue-ish: the red channel is the lit share
    // rescaled from [flat red, 1] to [0, 1].
    let lit_share = |v: f32| ((v - flat[0]) / (1.0 - flat[0])) as f64;
    for (c, px) in row.iter().enumerate() {
        let got = lit_share(px[0]);
        let twin = twin_profile(&sampling, c as i32);
        let integral = cdf(filter, radius, EDGE - (c as f64 + 0.5));
        worst_twin = worst_twin.max((got - twin).abs());
        worst_cdf = worst_cdf.max((got - integral).abs());
    }
    // The twin weighs the same samples with the same f32 formula: agreement to float rounding.
    assert!(
        worst_twin < 1e-5,
        "{what}: edge profile off the CPU twin by {worst_twin}"
    );
    // 4 samples across a pixel integrate the filter by a midpoint rule, exact for the box and
    // within 0.01 for the smooth filters (set on lavapipe).
    let bound = 0.01;
    assert!(
        worst_cdf < bound,
        "{what}: edge profile off the filter's cumulative integral by {worst_cdf}"
    );
    let measured = spread(row.iter().map(|p| lit_share(p[0])));
    let predicted = spread((0..WIDTH).map(|c| cdf(filter, radius, EDGE - (c as f64 + 0.5))));
    eprintln!(
        "{what}: profile off twin {worst_twin:.1e}, off integral {worst_cdf:.4}; \
         spread {measured:.4} (integral {predicted:.4})"
    );
    (measured, predicted)
}

#[test]
fn every_filter_keeps_a_flat_image_flat_and_blurs_an_edge_as_its_weights_predict() {
    let Some(context) = common::context() else {
        return;
    };
    for filter in [Filter::Box, Filter::Tent, Filter::Mitchell] {
        let (measured, predicted) = check(&context, filter, filter.default_radius());
        assert!(
            (measured - predicted).abs() < 0.05 * predicted + 0.02,
            "{}: spread {measured} against {predicted}",
            filter.name()
        );
    }
    common::assert_no_validation_messages(&context);
}

/// A box wider than the pixel gathers its neighbours' samples: it may not take the path that
/// adds each pixel's own samples.
#[test]
fn a_box_wider_than_the_pixel_blurs_an_edge_as_its_weights_predict() {
    let Some(context) = common::context() else {
        return;
    };
    for radius in [1.0, 1.5] {
        let (measured, predicted) = check(&context, Filter::Box, radius);
        assert!(
            (measured - predicted).abs() < 0.05 * predicted + 0.02,
            "box radius {radius}: spread {measured} against {predicted}"
        );
    }
    common::assert_no_validation_messages(&context);
}

#[test]
fn an_edge_widens_in_proportion_to_the_filter_radius() {
    let Some(context) = common::context() else {
        return;
    };
    let spreads: Vec<(f64, f64)> = [1.0, 2.0, 3.0]
        .iter()
        .map(|&r| check(&context, Filter::Gaussian, r))
        .collect();
    for (i, &(measured, predicted)) in spreads.iter().enumerate() {
        let r = (i + 1) as f64;
        assert!(
            (measured - predicted).abs() < 0.05 * predicted,
            "gaussian radius {r}: spread {measured} against {predicted}"
        );
        // Linear in the radius: spread(r) / spread(1) = r within 5 %.
        let ratio = measured / spreads[0].0;
        assert!(
            (ratio - r).abs() < 0.05 * r,
            "gaussian radius {r}: spread ratio {ratio} to radius 1"
        );
    }
    common::assert_no_validation_messages(&context);
}
