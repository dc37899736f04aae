//! Area lights on the GPU: the penumbra a straight edge casts on a floor, measured across the
//! film, against the similar-triangles width and the profile of the light's visible part.
//!
//! The light hangs at height H = 5 above the floor, centred over the edge of an opaque sheet at
//! height h = 1 that covers x < 0. From a floor point at x, a light point at lx is visible when
//! lx ≥ −x·(H − h)/h, so the shadow's edge is a penumbra of width 2R·h/(H − h) = R/2 for a
//! light of half-width R, across which the lit fraction is P(lx ≥ −4x): a circular segment's
//! share of a disk (and of a sphere, whose visible cap looks like a disk from this far), a
//! linear ramp for a rectangle. The camera looks straight down from under the sheet, so each
//! image column is a floor x and each row a repeat of the profile. Films are divided by the
//! unshadowed film of a point light at the light's centre.
//! Tolerances were set on lavapipe (llvmpipe).

mod common;

use luch::render::{CameraBasis, Frame, RenderOptions};
use luch::scene::Scene;

const WIDTH: u32 = 160;
const HEIGHT: u32 = 12;
/// Light half-width and the heights of light, sheet and camera.
const R: f64 = 0.5;
const LIGHT_Y: f64 = 5.0;
const SHEET_Y: f64 = 1.0;
const EYE_Y: f64 = 0.8;
/// Width of the full penumbra by similar triangles.
const PENUMBRA: f64 = 2.0 * R * SHEET_Y / (LIGHT_Y - SHEET_Y);

fn scene(light: &str, sheet: bool) -> Scene {
    let sheet = if sheet {
        format!(
            "[[objects]]\ntype = \"triangle\"\nvertices = [[-50, {SHEET_Y}, -50], [0, {SHEET_Y}, -50], [0, {SHEET_Y}, 50]]\n\
             [[objects]]\ntype = \"triangle\"\nvertices = [[-50, {SHEET_Y}, -50], [0, {SHEET_Y}, 50], [-50, {SHEET_Y}, 50]]\n"
        )
    } else {
        String::new()
    };
    common::scene(&format!(
        r#"
        [camera]
        position = [0, {EYE_Y}, 0]
        look_at = [0, 0, 0]
        up = [0, 0, -1]
        fov = 90
        fov_axis = "horizontal"
        width = {WIDTH}
        height = {HEIGHT}
        [[lights]]
        position = [0, {LIGHT_Y}, 0]
        {light}
        [materials.floor]
        ambient = 0
        diffuse = 1
        [[objects]]
        type = "plane"
        point = [0, 0, 0]
        normal = [0, 1, 0]
        material = "floor"
        {sheet}
        "#
    ))
}

fn render(scene: &Scene) -> Frame {
    let context = common::context().expect("a Vulkan device");
    let samples = scene.shadow_rays_per_hit();
    // Room for every shadow ray of the frame at once, so no wave is traced twice.
    let options = RenderOptions {
        shadow_capacity: Some(WIDTH * HEIGHT * samples),
        ..Default::default()
    };
    common::render(&context, scene, options)
}

/// The floor x seen by each image column.
fn column_x(scene: &Scene) -> Vec<f64> {
    let basis = CameraBasis::new(scene);
    (0..WIDTH)
        .map(|c| {
            let d = basis.ray_direction(c, HEIGHT / 2, WIDTH, HEIGHT).as_dvec3();
            EYE_Y * d.x / -d.y
        })
        .collect()
}

/// The film of the unshadowed light at floor point (x, 0, z): N·L = H/|p − light| (Ip = kd =
/// Od = 1). Averaging N·L over the light's points instead changes it by under 0.2 % here.
fn unshadowed(x: f64, z: f64) -> f64 {
    LIGHT_Y / (x * x + z * z + LIGHT_Y * LIGHT_Y).sqrt()
}

/// The lit fraction per column of `scene` rendered: the film's red channel over the
/// unshadowed light's, averaged over the rows.
fn profile(scene: &Scene) -> Vec<f64> {
    let frame = render(scene);
    let basis = CameraBasis::new(scene);
    (0..WIDTH)
        .map(|c| {
            let ratio: f64 = (0..HEIGHT)
                .map(|r| {
                    let d = basis.ray_direction(c, r, WIDTH, HEIGHT).as_dvec3();
                    let (x, z) = (EYE_Y * d.x / -d.y, EYE_Y * d.z / -d.y);
                    f64::from(frame.film[(r * WIDTH + c) as usize][0]) / unshadowed(x, z)
                })
                .sum();
            ratio / f64::from(HEIGHT)
        })
        .collect()
}

/// The lit fraction at floor x of a light whose points' x, over R, has the CDF `cdf`.
fn lit_fraction(x: f64, cdf: fn(f64) -> f64) -> f64 {
    let a = (-x * (LIGHT_Y - SHEET_Y) / SHEET_Y / R).clamp(-1.0, 1.0);
    1.0 - cdf(a)
}

/// The x of a disk's points over its radius: the share of a unit disk left of a.
fn disk_cdf(a: f64) -> f64 {
    0.5 + (a * (1.0 - a * a).sqrt() + a.asin()) / std::f64::consts::PI
}

fn rectangle_cdf(a: f64) -> f64 {
    0.5 * (a + 1.0)
}

/// Where `profile` first rises through `level` (linear interpolation between columns).
fn crossing(xs: &[f64], profile: &[f64], level: f64) -> f64 {
    for i in 1..xs.len() {
        if profile[i - 1] < level && profile[i] >= level {
            let t = (level - profile[i - 1]) / (profile[i] - profile[i - 1]);
            return xs[i - 1] + t * (xs[i] - xs[i - 1]);
        }
    }
    f64::NAN
}

/// The penumbra's 2 %–98 % width, measured and predicted, and the largest and RMS deviation
/// of the profile from the prediction.
fn compare(xs: &[f64], measured: &[f64], cdf: fn(f64) -> f64) -> (f64, f64, f64, f64) {
    let predicted: Vec<f64> = xs.iter().map(|&x| lit_fraction(x, cdf)).collect();
    let width = |p: &[f64]| crossing(xs, p, 0.98) - crossing(xs, p, 0.02);
    let errors: Vec<f64> = measured
        .iter()
        .zip(&predicted)
        .map(|(m, p)| m - p)
        .collect();
    let worst = errors.iter().fold(0.0f64, |w, e| w.max(e.abs()));
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    (width(measured), width(&predicted), worst, rms)
}

#[test]
fn penumbrae_match_similar_triangles() {
    if common::context().is_none() {
        return;
    }
    let disk = |samples: u32| {
        format!("shape = \"disk\"\nnormal = [0, -1, 0]\nradius = {R}\nsamples = {samples}")
    };
    let xs = column_x(&scene("", true));

    // A point light: a hard edge at x = 0, every pixel either dark or lit by N·L = H/|p − light|.
    let point = render(&scene("", true));
    for (c, &x) in xs.iter().enumerate() {
        let i = (HEIGHT / 2 * WIDTH) as usize + c;
        let value = f64::from(point.film[i][0]);
        if x < -1e-3 {
            assert_eq!(
                value, 0.0,
                "point light: column {c} (x = {x:.4}) is in the shadow"
            );
        } else if x > 1e-3 {
            let lit = unshadowed(x, 0.0);
            assert!(
                (value - lit).abs() < 1e-4,
                "point light: column {c}: {value} vs {lit}"
            );
        }
    }

    println!("full penumbra by similar triangles: {PENUMBRA:.4}");
    let mut rms_by_samples = Vec::new();
    for samples in [4, 256] {
        let measured = profile(&scene(&disk(samples), true));
        let (width, predicted, worst, rms) = compare(&xs, &measured, disk_cdf);
        println!(
            "disk, {samples} samples: 2–98 % width {width:.4} (predicted {predicted:.4}), \
             largest deviation {worst:.4}, rms {rms:.4}"
        );
        rms_by_samples.push(rms);
        if samples == 256 {
            assert!((width - predicted).abs() < 0.02 * PENUMBRA.max(predicted) + 0.01);
            assert!(worst < 0.03, "largest deviation {worst}");
        }
    }
    assert!(
        rms_by_samples[1] < 0.5 * rms_by_samples[0],
        "more samples converge: rms {rms_by_samples:?}"
    );

    let rectangle = "shape = \"rectangle\"\nedge1 = [1, 0, 0]\nedge2 = [0, 0, 1]\nsamples = 64";
    let sphere = format!("shape = \"sphere\"\nradius = {R}\nsamples = 64");
    for (name, light, cdf) in [
        (
            "rectangle",
            rectangle.to_owned(),
            rectangle_cdf as fn(f64) -> f64,
        ),
        ("sphere", sphere, disk_cdf),
    ] {
        let measured = profile(&scene(&light, true));
        let (width, predicted, worst, rms) = compare(&xs, &measured, cdf);
        println!(
            "{name}, 64 samples: 2–98 % width {width:.4} (predicted {predicted:.4}), largest \
             deviation {worst:.4}, rms {rms:.4}"
        );
        assert!(
            (width - predicted).abs() < 0.05 * predicted + 0.01,
            "{name}: width {width}"
        );
        assert!(worst < 0.05, "{name}: largest deviation {worst}");
    }
}
