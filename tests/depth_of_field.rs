//! The thin-lens camera against the thin-lens formula. A point at depth d (along the view
//! axis) seen through a lens of radius A focused at F images on the plane in focus to a disc of
//! radius A·|d − F|/d around the point's pinhole image: the lens point l sends the ray through
//! q = P·F/d + l·(1 − F/d). On the image plane at distance 1 that is A·|d − F|/(d·F), and in
//! pixels, with H/(2·tan(fov/2)) pixels per unit, r = A·|d − F|·H / (2·d·F·tan(fov/2)).

mod common;

use luch::render::RenderOptions;
use luch::sampling::{Sampler, Sampling};
use luch::scene::Scene;

const WIDTH: u32 = 96;
const HEIGHT: u32 = 64;
const FOV_DEGREES: f64 = 40.0;
const APERTURE: f64 = 1.2;
const FOCUS: f64 = 5.0;
/// Radius of each sphere's own pinhole image, in pixels.
const SPHERE_PX: f64 = 2.0;

fn px_per_unit() -> f64 {
    HEIGHT as f64 / (2.0 * (FOV_DEGREES / 2.0).to_radians().tan())
}

/// A sphere at depth `d` whose pinhole image is centred `dx` pixels right of the image's centre
/// and has radius SPHERE_PX: (centre, radius).
fn sphere_at(d: f64, dx: f64) -> ([f64; 3], f64) {
    let x = dx / px_per_unit() * d;
    let r = SPHERE_PX / px_per_unit() * d;
    ([x, 0.0, -d], r)
}

/// Depths: in front of the plane in focus, on it, behind it; and where their images centre.
const SPHERES: [(f64, f64); 3] = [(3.0, -24.0), (FOCUS, 0.0), (10.0, 24.0)];

fn scene(lens: &str, sampling: Sampling) -> Scene {
    let mut text = format!(
        r#"
        ambient = [1, 1, 1]
        [camera]
        position = [0, 0, 0]
        look_at = [0, 0, -1]
        fov = {FOV_DEGREES}
        width = {WIDTH}
        height = {HEIGHT}
        {lens}
        [materials.emitter]
        ambient = 1.0
        diffuse = 0.0
        "#
    );
    for (d, dx) in SPHERES {
        let (c, r) = sphere_at(d, dx);
        text += &format!(
            "[[objects]]\ntype = \"sphere\"\ncenter = {c:?}\nradius = {r}\nmaterial = \"emitter\"\n"
        );
    }
    let mut scene = common::scene(&text);
    scene.render.sampling = sampling;
    scene
}

/// Energy, centroid (pixels from the image's centre) and mean squared distance from the
/// centroid of the film's red channel over columns [x0, x1).
fn moments(film: &[[f32; 3]], x0: u32, x1: u32) -> (f64, [f64; 2], f64) {
    let (mut e, mut sx, mut sy) = (0.0, 0.0, 0.0);
    let at = |x: u32, y: u32| {
        (
            x as f64 + 0.5 - WIDTH as f64 / 2.0,
            y as f64 + 0.5 - HEIGHT as f64 / 2.0,
        )
    };
    for y in 0..HEIGHT {
        for x in x0..x1 {
            let v = film[(y * WIDTH + x) as usize][0] as f64;
            let (px, py) = at(x, y);
            e += v;
            sx += v * px;
            sy += v * py;
        }
    }
    let c = [sx / e, sy / e];
    let mut m2 = 0.0;
    for y in 0..HEIGHT {
        for x in x0..x1 {
            let v = film[(y * WIDTH + x) as usize][0] as f64;
            let (px, py) = at(x, y);
            m2 += v * ((px - c[0]).powi(2) + (py - c[1]).powi(2));
        }
    }
    (e, c, m2 / e)
}

#[test]
fn blur_discs_have_the_thin_lens_radius() {
    let Some(context) = common::context() else {
        return;
    };
    let sampling = Sampling {
        samples: 10,
        sampler: Sampler::Jittered,
        seed: 1,
        ..Sampling::default()
    };
    let lens = format!("aperture = {APERTURE}\nfocus_distance = {FOCUS}");
    let frame = common::render(&context, &scene(&lens, sampling), RenderOptions::default());
    // Columns of each sphere's blur: the discs (radius ≤ 16 px with the sphere) stay apart.
    let columns = [(0, 42), (42, 55), (55, WIDTH)];
    for ((d, dx), (x0, x1)) in SPHERES.into_iter().zip(columns) {
        let (energy, centre, m2) = moments(&frame.film, x0, x1);
        let expected = APERTURE * (d - FOCUS).abs() * px_per_unit() / (d * FOCUS);
        // A uniform disc of radius R has mean squared radius R²/2; the sphere's own image adds
        // SPHERE_PX²/2 and the pixels' box 1/6.
        let radius = (2.0 * (m2 - SPHERE_PX * SPHERE_PX / 2.0 - 1.0 / 6.0))
            .max(0.0)
            .sqrt();
        // Each lens point sees the sphere's image, moved: off the axis by θ (tan θ = dx / px
        // per unit) a small sphere's image grows by 1/cos θ over π·SPHERE_PX².
        let cos = 1.0 / (1.0 + (dx / px_per_unit()).powi(2)).sqrt();
        let area = std::f64::consts::PI * SPHERE_PX * SPHERE_PX / cos;
        eprintln!(
            "depth {d}: blur radius {radius:.3} px, thin lens {expected:.3} px; centre \
             ({:.3}, {:.3}) vs ({dx}, 0); energy {energy:.3} vs {area:.3}",
            centre[0], centre[1]
        );
        if expected > 0.0 {
            assert!(
                (radius / expected - 1.0).abs() < 0.05,
                "depth {d}: blur radius {radius} px, thin lens {expected} px"
            );
        } else {
            // On the plane in focus only the sphere's own depth blurs it (< 1/2 px here).
            assert!(radius < 1.0, "depth {d}, in focus: blur radius {radius} px");
        }
        // 100 lens samples a pixel: the centroid of about 1300 hits wanders by R/(2√1300),
        // 0.2 px for R = 14; three of those.
        assert!(
            (centre[0] - dx).abs() < 0.6 && centre[1].abs() < 0.6,
            "depth {d}: blur centred at {centre:?}, pinhole image at ({dx}, 0)"
        );
        assert!(
            (energy / area - 1.0).abs() < 0.1,
            "depth {d}: energy {energy} against the sphere's image {area}"
        );
    }
    common::assert_no_validation_messages(&context);
}

#[test]
fn no_aperture_is_the_pinhole_camera_bit_for_bit() {
    let Some(context) = common::context() else {
        return;
    };
    let sampling = Sampling {
        samples: 2,
        sampler: Sampler::Jittered,
        seed: 4,
        ..Sampling::default()
    };
    let pinhole = common::render(&context, &scene("", sampling), RenderOptions::default());
    let closed = common::render(
        &context,
        &scene("aperture = 0\nfocus_distance = 3", sampling),
        RenderOptions::default(),
    );
    let bits = |f: &luch::render::Frame| -> Vec<u32> {
        f.film.iter().flatten().map(|v| v.to_bits()).collect()
    };
    assert!(
        bits(&pinhole) == bits(&closed),
        "aperture 0 changes the film"
    );
    assert_eq!(pinhole.rgba8, closed.rgba8);
}
