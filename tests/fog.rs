//! Fog on the GPU against its closed form: a camera looking at an ambient-only wall through
//! uniform fog and through ground fog, each pixel `T·L + (1 − T)·C` with T computed here in f64
//! from the segment, and the sky behind, which uniform fog hides and ground fog thins.
//! Tolerances were set on lavapipe (llvmpipe): the fixed-point film holds 1/65536 and the
//! kernels' exp is a few ulps off.

mod common;

use glam::DVec3;
use luch::render::{CameraBasis, RenderOptions};
use luch::scene::Scene;

const WALL: [f64; 3] = [0.2, 0.4, 0.6];
const FOG: [f64; 3] = [0.9, 0.5, 0.1];
const SKY: [f64; 3] = [0.1, 0.3, 1.0];
/// Camera height; the wall is the face z = −10 of a box whose top is at the camera's height.
const EYE_Y: f64 = 1.0;
const WALL_Z: f64 = 10.0;

fn scene(fog: &str) -> Scene {
    common::scene(&format!(
        r#"
        background = [{}, {}, {}]
        ambient = [1, 1, 1]
        {fog}
        [camera]
        position = [0, {EYE_Y}, 0]
        look_at = [0, {EYE_Y}, -1]
        fov = 40
        width = 48
        height = 32
        [materials.wall]
        ambient = 1
        diffuse = 0
        color = [{}, {}, {}]
        [[objects]]
        type = "box"
        min = [-100, -100, -11]
        max = [100, {EYE_Y}, -{WALL_Z}]
        material = "wall"
        "#,
        SKY[0], SKY[1], SKY[2], WALL[0], WALL[1], WALL[2]
    ))
}

/// Renders `scene` and checks every pixel against `T·L + (1 − T)·C`, with `transmittance`
/// giving T for a unit direction and a segment length (infinite for the sky). Returns the
/// largest difference and the range of T seen on the wall and in the sky.
fn check(scene: &Scene, transmittance: impl Fn(DVec3, f64) -> f64) -> (f64, [f64; 4]) {
    let context = common::context().expect("a Vulkan device");
    let frame = common::render(&context, scene, RenderOptions::default());
    let basis = CameraBasis::new(scene);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut worst = 0.0f64;
    let mut range = [f64::MAX, f64::MIN, f64::MAX, f64::MIN];
    for y in 0..h {
        for x in 0..w {
            let d = basis.ray_direction(x, y, w, h).as_dvec3();
            let (s, behind) = if d.y < 0.0 {
                (WALL_Z / -d.z, WALL)
            } else {
                (f64::INFINITY, SKY)
            };
            let t = transmittance(d, s);
            let r = if d.y < 0.0 {
                &mut range[..2]
            } else {
                &mut range[2..]
            };
            r[0] = r[0].min(t);
            r[1] = r[1].max(t);
            let got = frame.film[(y * w + x) as usize];
            for c in 0..3 {
                let want = t * behind[c] + (1.0 - t) * FOG[c];
                worst = worst.max((f64::from(got[c]) - want).abs());
            }
        }
    }
    (worst, range)
}

#[test]
fn uniform_fog_follows_beer_lambert_and_hides_the_sky() {
    if common::context().is_none() {
        return;
    }
    let distance = 8.0;
    let scene = scene(&format!(
        "fog = {{ color = [{}, {}, {}], distance = {distance} }}",
        FOG[0], FOG[1], FOG[2]
    ));
    let (worst, range) = check(&scene, |_, s| (-s / distance).exp());
    println!("uniform fog: largest |film − T·L − (1 − T)·C| {worst:.2e}; wall T {range:.4?}");
    assert!(
        range[0] > 0.2 && range[1] < 0.3,
        "the wall is ~10.5 units off: {range:?}"
    );
    assert_eq!(range[2..], [0.0, 0.0], "the sky is an infinite segment");
    assert!(worst < 2e-4, "largest difference {worst}");
}

#[test]
fn ground_fog_follows_its_integral_and_thins_upwards() {
    if common::context().is_none() {
        return;
    }
    let (distance, h) = (8.0, 0.3);
    let scene = scene(&format!(
        "fog = {{ color = [{}, {}, {}], distance = {distance}, height_falloff = {h} }}",
        FOG[0], FOG[1], FOG[2]
    ));
    // τ = ∫₀ˢ exp(−h·(y₀ + t·dy)) dt / distance.
    let (worst, range) = check(&scene, |d, s| {
        let base = (-h * EYE_Y).exp();
        let tau = if s.is_infinite() {
            base / (h * d.y * distance)
        } else {
            base * (1.0 - (-h * d.y * s).exp()) / (h * d.y * distance)
        };
        (-tau).exp()
    });
    println!("ground fog: largest |film − T·L − (1 − T)·C| {worst:.2e}; wall T, sky T {range:.4?}");
    assert!(
        range[2] < 0.05 && range[3] > 0.3,
        "sky T from the horizon up: {range:?}"
    );
    assert!(worst < 2e-4, "largest difference {worst}");
}
