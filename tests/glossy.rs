//! Rough reflection and transmission on the GPU: the blur a rough mirror and a frosted sheet
//! give the image of a straight edge, against the Phong lobe's analytic spread; and the shading
//! of scenes without area lights, roughness or fog, bit for bit as before those existed.
//!
//! The edge: a bright, ambient-only box fills x > 0 of a slab a few units away; the camera
//! looks at it through a frosted sheet, or at its image in a rough mirror, straight on. A
//! secondary ray leaving at angle α from the perfect direction, at azimuth φ, lands off by
//! tan α·cos φ in x-slope, so a pixel whose perfect ray lands at slope u from the edge is bright
//! with probability P(X > −u), X = tan α·cos φ. Summing |pixel − step| over a row, in units of
//! u, measures E|X| = E[tan α]·2/π, which the Phong density (n + 1)/(2π)·cosⁿα gives by
//! quadrature. Tolerances were set on lavapipe (llvmpipe).

mod common;

use glam::Vec3;
use luch::render::{Atomics, CameraBasis, Frame, RenderOptions};
use luch::sampling::lobe::{phong_exponent, rough_direction};
use luch::sampling::random4;
use luch::scene::Scene;

const WIDTH: u32 = 128;
const HEIGHT: u32 = 96;

/// FNV-1a over the bits of a film.
fn film_hash(film: &[[f32; 3]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in film.iter().flatten() {
        for b in v.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

fn showcase(name: &str, width: u32, height: u32) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    let mut scene = Scene::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
    scene.camera.width = width;
    scene.camera.height = height;
    scene
}

/// Films of the showcase scenes at 96×64, hashed on lavapipe (llvmpipe, LLVM 15.0.6) at the
/// commit before area lights, rough surfaces and fog were added.
const BEFORE: [(&str, u64); 2] = [
    ("whitted.toml", 0x079c_f90b_f548_aa8b),
    ("objects.toml", 0x2aa6_ab91_7425_1b60),
];

#[test]
fn scenes_without_the_new_effects_render_the_same_bits_as_before() {
    let Some(context) = common::context() else {
        return;
    };
    if !context.info.name.starts_with("llvmpipe") {
        eprintln!(
            "note: the hashes were taken on llvmpipe; {} skipped",
            context.info.name
        );
        return;
    }
    for (i, (name, before)) in BEFORE.into_iter().enumerate() {
        // Both ways of reserving shadow slots, which loop over the lights' samples apart.
        let atomics = if i == 0 {
            Atomics::PerWorkgroup
        } else {
            Atomics::PerRay
        };
        let options = RenderOptions {
            atomics,
            ..Default::default()
        };
        let frame = common::render(&context, &showcase(name, 96, 64), options);
        assert_eq!(
            film_hash(&frame.film),
            before,
            "{name} ({atomics:?}) changed"
        );
    }
}

/// An edge in x = 0 seen straight on through `surface` (an object with material "surface") with
/// the bright box `box_z` (its z range).
fn edge_scene(surface_material: &str, surface: &str, box_z: [f64; 2]) -> Scene {
    common::scene(&format!(
        r#"
        ambient = [1, 1, 1]
        [render]
        max_depth = 2
        [camera]
        position = [0, 0, 0]
        look_at = [0, 0, -1]
        fov = 33.398488
        fov_axis = "horizontal"
        width = {WIDTH}
        height = {HEIGHT}
        [materials.surface]
        ambient = 0
        diffuse = 0
        {surface_material}
        [materials.bright]
        ambient = 1
        diffuse = 0
        [[objects]]
        {surface}
        material = "surface"
        [[objects]]
        type = "box"
        min = [0, -100, {}]
        max = [100, 100, {}]
        material = "bright"
        "#,
        box_z[0], box_z[1]
    ))
}

/// E|X| measured from the film: Σ |pixel − step| · Δu over each row, averaged over the rows,
/// where a column's perfect ray lands at slope `u_per_sx`·sx from the edge.
fn measured_spread(scene: &Scene, frame: &Frame, u_per_sx: f64) -> f64 {
    let basis = CameraBasis::new(scene);
    let mut total = 0.0;
    for r in 0..HEIGHT {
        let sx: Vec<f64> = (0..WIDTH)
            .map(|c| {
                let d = basis.ray_direction(c, r, WIDTH, HEIGHT).as_dvec3();
                d.x / -d.z
            })
            .collect();
        let du = (sx[1] - sx[0]) * u_per_sx;
        for (c, &s) in sx.iter().enumerate() {
            let v = f64::from(frame.film[(r * WIDTH + c as u32) as usize][0]);
            let step = if s > 0.0 { 1.0 } else { 0.0 };
            total += (v - step).abs() * du;
        }
    }
    total / f64::from(HEIGHT)
}

/// E|X| predicted by the CPU twin of the lobe with this scene's exact geometry (every pixel's
/// own perfect direction, not only the straight-on one): `draws` lobe directions per pixel,
/// each bright when it reaches the box's face `box_z` at x > 0.
fn twin_spread(scene: &Scene, u_per_sx: f64, r: f32, mirror: bool, box_z: f32) -> f64 {
    let basis = CameraBasis::new(scene);
    let draws = 128;
    let mut total = 0.0;
    for row in 0..HEIGHT {
        let sx: Vec<f64> = (0..WIDTH)
            .map(|c| {
                let d = basis.ray_direction(c, row, WIDTH, HEIGHT).as_dvec3();
                d.x / -d.z
            })
            .collect();
        let du = (sx[1] - sx[0]) * u_per_sx;
        for c in 0..WIDTH {
            let d = basis.ray_direction(c, row, WIDTH, HEIGHT);
            let hit = d / -d.z;
            let (perfect, side) = if mirror {
                (Vec3::new(d.x, d.y, -d.z), Vec3::Z)
            } else {
                (d, -Vec3::Z)
            };
            let bright = (0..draws)
                .filter(|&k| {
                    let u = random4([c, row], k, 0, 99, 1);
                    let w = rough_direction(perfect, r, side, [u[0], u[1]]);
                    let t = (box_z - hit.z) / w.z;
                    t > 0.0 && hit.x + t * w.x > 0.0
                })
                .count();
            let p = bright as f64 / f64::from(draws);
            let step = if sx[c as usize] > 0.0 { 1.0 } else { 0.0 };
            total += (p - step).abs() * du;
        }
    }
    total / f64::from(HEIGHT)
}

/// E|tan α · cos φ| under the Phong density of roughness r, by quadrature:
/// E[tan α] = ∫ tan α (n + 1) cosⁿα sin α dα over [0, π/2], and E|cos φ| = 2/π.
fn predicted_spread(r: f32) -> f64 {
    let n = f64::from(phong_exponent(r));
    let steps = 20_000;
    let h = std::f64::consts::FRAC_PI_2 / f64::from(steps);
    let mut sum = 0.0;
    for i in 0..steps {
        let a = (f64::from(i) + 0.5) * h;
        sum += a.tan() * (n + 1.0) * a.cos().powf(n) * a.sin() * h;
    }
    sum * 2.0 / std::f64::consts::PI
}

#[test]
fn rough_mirror_and_frosted_sheet_blur_as_the_lobe_predicts() {
    let Some(context) = common::context() else {
        return;
    };
    let r = 0.15;
    let straight_on = predicted_spread(r);
    // The box is a thin slab, so no ray reaches its bright side face x = 0 instead of its front.
    // The mirror at z = −1 faces the camera; the box's face z = 3 is 4 units from it, and a
    // perfect reflection lands at x = 5·sx, so u = 1.25·sx.
    let mirror = edge_scene(
        &format!("reflectivity = 1\nreflection_roughness = {r}"),
        "type = \"plane\"\npoint = [0, 0, -1]\nnormal = [0, 0, 1]",
        [3.0, 3.01],
    );
    // The sheet at z = −1; the box's face z = −4 is 3 units behind it: x = 4·sx, u = 4/3·sx.
    let sheet = edge_scene(
        &format!("transmissivity = 1\ntransmission_roughness = {r}"),
        "type = \"plane\"\npoint = [0, 0, -1]\nnormal = [0, 0, 1]",
        [-4.01, -4.0],
    );
    for (name, scene, u_per_sx, box_z) in [
        ("mirror", mirror, 1.25, 3.0),
        ("sheet", sheet, 4.0 / 3.0, -4.0),
    ] {
        let frame = common::render(&context, &scene, RenderOptions::default());
        let measured = measured_spread(&scene, &frame, u_per_sx);
        let predicted = twin_spread(&scene, u_per_sx, r, name == "mirror", box_z);
        println!(
            "{name}, roughness {r}: E|X| measured {measured:.4}, predicted {predicted:.4} \
             (straight on, by quadrature: {straight_on:.4})"
        );
        // The off-axis pixels see the lobe a little wider than straight on.
        assert!((predicted / straight_on - 1.0).abs() < 0.1);
        // About 3 % statistical error in each (Bernoulli pixels, 96 rows).
        assert!(
            (measured / predicted - 1.0).abs() < 0.1,
            "{name}: E|X| {measured} vs {predicted}"
        );
    }
}

#[test]
fn roughness_zero_is_a_sharp_edge() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = edge_scene(
        "reflectivity = 1\nreflection_roughness = 0",
        "type = \"plane\"\npoint = [0, 0, -1]\nnormal = [0, 0, 1]",
        [3.0, 3.01],
    );
    let frame = common::render(&context, &scene, RenderOptions::default());
    let measured = measured_spread(&scene, &frame, 1.25);
    assert_eq!(measured, 0.0, "a perfect mirror shows the edge sharp");
}
