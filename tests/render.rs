//! Whole renders on the GPU against analytic expectations and CPU predictions made with the
//! f64 reference (src/reference/): silhouettes, shadows, mirrors, refraction, ray counts.
//! Film values are compared in linear float; tolerances were set on lavapipe (llvmpipe).

mod common;

use glam::{DVec3, Vec3};
use luch::reference;
use luch::render::{CameraBasis, FilmAtomics, Frame, OutputEncoding, RenderOptions};
use luch::scene::Scene;

fn pixel_ray(scene: &Scene, x: u32, y: u32) -> (DVec3, DVec3) {
    let basis = CameraBasis::new(scene);
    let c = &scene.camera;
    (
        c.position.as_dvec3(),
        basis.ray_direction(x, y, c.width, c.height).as_dvec3(),
    )
}

fn film(frame: &Frame, x: u32, y: u32) -> Vec3 {
    Vec3::from(frame.film[(y * frame.width + x) as usize])
}

/// Distance from the line o + t·d (unit d) to a point.
fn line_distance(o: DVec3, d: DVec3, p: DVec3) -> f64 {
    let op = p - o;
    (op - d * op.dot(d)).length()
}

#[test]
fn sphere_silhouette_matches_projected_area() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = common::scene(
        r#"
        ambient = [1, 1, 1]
        [camera]
        position = [0, 0, 5]
        look_at = [0, 0, 0]
        fov = 40
        width = 256
        height = 256
        [materials.flat]
        ambient = 1.0
        diffuse = 0.0
        [[objects]]
        type = "sphere"
        center = [0, 0, 0]
        radius = 1.0
        material = "flat"
        "#,
    );
    let frame = common::render(&context, &scene, RenderOptions::default());
    let covered = frame.film.iter().filter(|p| p[0] > 0.5).count() as f64;
    // A sphere of radius r seen from distance D subtends asin(r/D); on the image plane at
    // distance 1 its silhouette is a disc of radius tan(asin(r/D)).
    let rho = (1.0f64 / 5.0).asin().tan();
    let tan_half = (20.0f64).to_radians().tan();
    let pixel_area = (2.0 * tan_half / 256.0) * (2.0 * tan_half / 256.0);
    let expected = std::f64::consts::PI * rho * rho / pixel_area;
    let error = (covered - expected).abs() / expected;
    assert!(
        error < 0.01,
        "silhouette {covered} px, projected area {expected:.1} px ({:.3} %)",
        error * 100.0
    );
}

#[test]
fn shadow_falls_where_geometry_puts_it() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = common::scene(
        r#"
        ambient = [1, 1, 1]
        [camera]
        position = [0, 6, 6]
        look_at = [0, 0, 0]
        fov = 45
        width = 160
        height = 120
        [render]
        shadows = "opaque"
        [[lights]]
        position = [1.5, 5, 0.5]
        [materials.matte]
        ambient = 0.2
        diffuse = 0.8
        [[objects]]
        type = "plane"
        point = [0, 0, 0]
        normal = [0, 1, 0]
        material = "matte"
        [[objects]]
        type = "sphere"
        center = [0, 1, 0]
        radius = 0.6
        material = "matte"
        "#,
    );
    let frame = common::render(&context, &scene, RenderOptions::default());
    let light = scene.lights[0].position.as_dvec3();
    let (center, radius) = (DVec3::new(0.0, 1.0, 0.0), 0.6);
    let (mut shadowed, mut lit, mut wrong) = (0, 0, Vec::new());
    for y in 0..120 {
        for x in 0..160 {
            let (o, d) = pixel_ray(&scene, x, y);
            let Some((0, t)) = reference::closest_hit(&scene.objects, o, d) else {
                continue;
            };
            if line_distance(o, d, center) < radius * 1.02 {
                continue; // near the sphere's silhouette
            }
            let p = o + t * d;
            let to_light = (light - p).normalize();
            let miss_distance = line_distance(p, to_light, center);
            if (miss_distance - radius).abs() < 0.02 * radius {
                continue; // on the shadow's edge
            }
            let in_shadow = miss_distance < radius;
            let value = film(&frame, x, y).x;
            // Shadowed floor shows only the ambient term ka·Ia·Od = 0.2.
            let rendered_shadow = value < 0.2 + 1e-3;
            if in_shadow {
                shadowed += 1;
            } else {
                lit += 1;
            }
            if in_shadow != rendered_shadow {
                wrong.push((x, y, value, in_shadow));
            }
        }
    }
    assert!(
        shadowed > 100 && lit > 1000,
        "{shadowed} shadowed, {lit} lit pixels predicted"
    );
    if !wrong.is_empty() {
        let path = common::save_debug_image("shadow_mismatch", 160, 120, |x, y| {
            let v = (film(&frame, x, y).x.min(1.0) * 255.0) as u8;
            if wrong.iter().any(|w| w.0 == x && w.1 == y) {
                [255, 0, 0]
            } else {
                [v, v, v]
            }
        });
        panic!(
            "{} pixels disagree with the predicted shadow (first {:?}); see {path}",
            wrong.len(),
            wrong[0]
        );
    }
}

#[test]
fn mirror_shows_the_reflected_colour() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = common::scene(
        r#"
        background = [0.1, 0.2, 0.3]
        ambient = [1, 1, 1]
        [camera]
        position = [0, 1.2, 6]
        look_at = [0, 0.3, 0]
        fov = 50
        width = 128
        height = 96
        [materials.mirror]
        ambient = 0.0
        diffuse = 0.0
        reflectivity = 0.8
        [materials.red]
        ambient = 1.0
        diffuse = 0.0
        color = [1, 0, 0]
        [[objects]]
        type = "plane"
        point = [0, 0, 0]
        normal = [0, 1, 0]
        material = "mirror"
        [[objects]]
        type = "sphere"
        center = [0, 1.5, 0]
        radius = 1.0
        material = "red"
        "#,
    );
    let frame = common::render(&context, &scene, RenderOptions::default());
    let center = DVec3::new(0.0, 1.5, 0.0);
    let (mut red, mut sky, mut checked) = (0, 0, 0);
    for y in 0..96 {
        for x in 0..128 {
            let (o, d) = pixel_ray(&scene, x, y);
            let Some((0, t)) = reference::closest_hit(&scene.objects, o, d) else {
                continue;
            };
            let p = o + t * d;
            let r = DVec3::new(d.x, -d.y, d.z);
            if (line_distance(p, r, center) - 1.0).abs() < 0.01
                || line_distance(o, d, center) < 1.01
            {
                continue; // the reflection's silhouette, or the sphere itself in front
            }
            let sees_red =
                reference::intersect_sphere(p, r, center, 1.0, 1e-9, f64::INFINITY).is_some();
            let expected = if sees_red {
                Vec3::new(0.8, 0.0, 0.0)
            } else {
                0.8 * Vec3::new(0.1, 0.2, 0.3)
            };
            let got = film(&frame, x, y);
            assert!(
                (got - expected).abs().max_element() < 1e-3,
                "pixel ({x}, {y}): {got} expected {expected}"
            );
            checked += 1;
            if sees_red {
                red += 1
            } else {
                sky += 1
            }
        }
    }
    assert!(
        red > 200 && sky > 200 && checked > 3000,
        "{red} red, {sky} sky of {checked}"
    );
}

const GLASS_WALL: &str = r#"
    background = [0, 0, 0]
    ambient = [1, 1, 1]
    [camera]
    position = [0, 0, 6]
    look_at = [0, 0, 0]
    fov = 30
    width = 128
    height = 128
    [materials.red]
    ambient = 1.0
    diffuse = 0.0
    color = [1, 0, 0]
    [materials.blue]
    ambient = 1.0
    diffuse = 0.0
    color = [0, 0, 1]
    [materials.glass]
    ambient = 0.0
    diffuse = 0.0
    transmissivity = 1.0
    ior = 1.5
    [[objects]]
    type = "triangle"
    vertices = [[-6, 0, -3], [6, 0, -3], [6, 6, -3]]
    material = "red"
    [[objects]]
    type = "triangle"
    vertices = [[-6, 0, -3], [6, 6, -3], [-6, 6, -3]]
    material = "red"
    [[objects]]
    type = "triangle"
    vertices = [[-6, -6, -3], [6, -6, -3], [6, 0, -3]]
    material = "blue"
    [[objects]]
    type = "triangle"
    vertices = [[-6, -6, -3], [6, 0, -3], [-6, 0, -3]]
    material = "blue"
"#;

#[test]
fn glass_sphere_flips_what_lies_behind_it() {
    let Some(context) = common::context() else {
        return;
    };
    let without = common::scene(GLASS_WALL);
    let with = common::scene(&format!(
        "{GLASS_WALL}\n[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1.0\nmaterial = \"glass\"\n"
    ));
    let plain = common::render(&context, &without, RenderOptions::default());
    let lens = common::render(&context, &with, RenderOptions::default());
    // The sphere covers about ±24 pixels around the centre row; sample inside and well outside.
    for (x, y) in [(64, 50), (60, 54), (70, 46)] {
        assert!(
            film(&plain, x, y).x > 0.9,
            "red above the split without glass"
        );
        let through = film(&lens, x, y);
        assert!(
            through.z > 0.9 && through.x < 0.1,
            "({x}, {y}) through the glass sees {through}, not the blue below"
        );
    }
    for (x, y) in [(64, 78), (60, 74)] {
        assert!(film(&plain, x, y).z > 0.9);
        let through = film(&lens, x, y);
        assert!(
            through.x > 0.9 && through.z < 0.1,
            "({x}, {y}) through the glass sees {through}, not the red above"
        );
    }
    for (x, y) in [(64, 10), (5, 64), (64, 120)] {
        assert_eq!(
            film(&plain, x, y),
            film(&lens, x, y),
            "outside the sphere nothing changes at ({x}, {y})"
        );
    }
}

const MIRROR_BALL: &str = r#"
    background = [0.2, 0.4, 0.6]
    [camera]
    position = [0, 0, 4]
    look_at = [0, 0, 0]
    fov = 40
    width = 64
    height = 64
    [materials.mirror]
    ambient = 0.0
    diffuse = 0.0
    reflectivity = 0.5
    [[objects]]
    type = "sphere"
    center = [0, 0, 0]
    radius = 1.0
    material = "mirror"
"#;

#[test]
fn max_depth_and_min_contribution_change_ray_counts_as_predicted() {
    let Some(context) = common::context() else {
        return;
    };
    let mut scene = common::scene(MIRROR_BALL);
    let pixels = 64 * 64;
    let predicted_hits = (0..64)
        .flat_map(|y| (0..64).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (o, d) = pixel_ray(&scene, x, y);
            reference::closest_hit(&scene.objects, o, d).is_some()
        })
        .count() as u32;

    scene.render.max_depth = 1;
    let deep = common::render(&context, &scene, RenderOptions::default()).stats;
    let b0 = deep.bounces[0];
    // f32 and f64 may disagree on a silhouette pixel or two.
    assert!(
        b0.hits.abs_diff(predicted_hits) <= 2,
        "{} hits, {predicted_hits} predicted",
        b0.hits
    );
    assert_eq!((b0.rays, b0.hits + b0.misses), (pixels, pixels));
    assert_eq!(
        (b0.spawned, b0.cut_depth, b0.cut_contribution),
        (b0.hits, 0, 0)
    );
    let b1 = deep.bounces[1];
    // A lone convex mirror never sees itself: every reflected ray escapes.
    assert_eq!(
        (b1.rays, b1.hits, b1.misses, b1.spawned),
        (b0.hits, 0, b0.hits, 0)
    );

    scene.render.max_depth = 0;
    let shallow = common::render(&context, &scene, RenderOptions::default()).stats;
    assert_eq!(shallow.bounces.len(), 1);
    assert_eq!(shallow.bounces[0].cut_depth, b0.hits);

    scene.render.max_depth = 1;
    scene.render.min_contribution = 0.6; // above the mirror's kr = 0.5
    let cut = common::render(&context, &scene, RenderOptions::default()).stats;
    assert_eq!(
        (cut.bounces[0].cut_contribution, cut.bounces[1].rays),
        (b0.hits, 0)
    );
}

fn whitted(width: u32, height: u32, max_depth: u32) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/whitted.toml");
    let mut scene = Scene::load(&path).expect("scenes/whitted.toml");
    scene.camera.width = width;
    scene.camera.height = height;
    scene.render.max_depth = max_depth;
    scene
}

#[test]
fn rays_are_conserved_across_bounces() {
    let Some(context) = common::context() else {
        return;
    };
    let shallow = common::render(&context, &whitted(192, 108, 2), RenderOptions::default()).stats;
    let deep = common::render(&context, &whitted(192, 108, 5), RenderOptions::default()).stats;
    for stats in [&shallow, &deep] {
        assert_eq!(stats.dropped(), 0);
        assert_eq!(stats.bounces[0].rays, 192 * 108);
        for (d, b) in stats.bounces.iter().enumerate() {
            assert_eq!(b.rays, b.hits + b.misses, "bounce {d}");
            assert!(b.shadow_unoccluded <= b.shadow_rays);
            let traced_next = stats.bounces.get(d + 1).map_or(0, |n| n.rays);
            // Spawned = traced at the next bounce (hit + missed) + cut off.
            assert_eq!(
                b.spawned,
                traced_next + b.cut_depth + b.cut_contribution,
                "bounce {d}"
            );
        }
    }
    // A deeper limit leaves the shallower bounces as they were...
    for d in 0..=2 {
        let (s, t) = (shallow.bounces[d], deep.bounces[d]);
        assert_eq!(
            (s.rays, s.hits, s.misses, s.spawned),
            (t.rays, t.hits, t.misses, t.spawned),
            "bounce {d}"
        );
    }
    // ...and what the shallow render cut at its last bounce is what the deep one traced next.
    assert_eq!(shallow.bounces[2].cut_depth, deep.bounces[3].rays);
    assert_eq!(deep.bounces[2].cut_depth, 0);
    assert!(deep.bounces[3].rays > 0 && deep.bounces[5].cut_depth > 0);
}

#[test]
fn queue_overflow_retraces_waves_without_losing_rays() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = whitted(96, 54, 4);
    let normal = common::render(&context, &scene, RenderOptions::default());
    let tiny = RenderOptions {
        wave_size: Some(96),
        ray_capacity: Some(96),
        shadow_capacity: Some(96),
        ..Default::default()
    };
    let squeezed = common::render(&context, &scene, tiny);
    assert!(
        squeezed.stats.retried_waves > 0,
        "tiny queues must overflow"
    );
    assert_eq!(squeezed.stats.dropped(), 0);
    assert_eq!(squeezed.stats.bounces, normal.stats.bounces);
    // Fixed-point film: the same rays give the same bits in any order.
    assert_eq!(squeezed.film, normal.film);
    assert_eq!(squeezed.rgba8, normal.rgba8);
}

#[test]
fn rays_that_cannot_fit_are_counted_as_dropped() {
    let Some(context) = common::context() else {
        return;
    };
    // Two lights and room for one shadow ray: even a one-pixel wave overflows.
    let scene = whitted(8, 6, 2);
    let options = RenderOptions {
        shadow_capacity: Some(1),
        ..Default::default()
    };
    let frame = common::render(&context, &scene, options);
    assert!(frame.stats.dropped() > 0);
    assert!(frame.stats.summary("dev", 8, 6).contains("DROPPED"));
}

#[test]
fn fixed_point_film_is_deterministic_and_agrees_with_float_atomics() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = whitted(160, 90, 4);
    let a = common::render(&context, &scene, RenderOptions::default());
    let b = common::render(&context, &scene, RenderOptions::default());
    assert_eq!(
        a.film, b.film,
        "fixed-point film must be bit-identical between runs"
    );
    if !context.float_atomics {
        eprintln!("note: device has no float atomics; float film not compared");
        return;
    }
    let float = RenderOptions {
        film: FilmAtomics::Float,
        ..Default::default()
    };
    let f = common::render(&context, &scene, float);
    let worst = a
        .film
        .iter()
        .zip(&f.film)
        .map(|(p, q)| (Vec3::from(*p) - Vec3::from(*q)).abs().max_element())
        .fold(0.0f32, f32::max);
    // Fixed point rounds each contribution to 2^-16; a pixel sums at most a few dozen.
    assert!(worst < 1e-3, "fixed vs float film differ by {worst}");
}

#[test]
fn srgb_and_linear_encodings_follow_the_film() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = whitted(64, 36, 3);
    let srgb = common::render(&context, &scene, RenderOptions::default());
    let linear = common::render(
        &context,
        &scene,
        RenderOptions {
            encoding: OutputEncoding::Linear,
            ..Default::default()
        },
    );
    let encode = |c: f32| {
        let c = c.clamp(0.0, 1.0);
        if c <= 0.0031308 {
            12.92 * c
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        }
    };
    for (i, p) in srgb.film.iter().enumerate() {
        for (ch, &value) in p.iter().enumerate() {
            let s = srgb.rgba8[4 * i + ch] as f32;
            let l = linear.rgba8[4 * i + ch] as f32;
            assert!((s - encode(value) * 255.0).abs() <= 1.0, "sRGB pixel {i}");
            assert!(
                (l - value.clamp(0.0, 1.0) * 255.0).abs() <= 1.0,
                "linear pixel {i}"
            );
        }
        assert_eq!(srgb.rgba8[4 * i + 3], 255);
    }
}

#[test]
fn camera_sees_objects_where_the_reference_does() {
    let Some(context) = common::context() else {
        return;
    };
    // Ambient-only materials make each object's pixels a known flat colour.
    let mut scene = whitted(96, 54, 0);
    scene.ambient = Vec3::ONE;
    scene.lights.clear();
    for (i, m) in scene.materials.iter_mut().enumerate() {
        *m = luch::scene::Material {
            ambient: 1.0,
            diffuse: 0.0,
            color: Vec3::new(0.1 + 0.2 * i as f32, 0.5, 0.9),
            ..Default::default()
        };
    }
    let frame = common::render(&context, &scene, RenderOptions::default());
    let mut agree = 0;
    let total = 96 * 54;
    for y in 0..54 {
        for x in 0..96 {
            let (o, d) = pixel_ray(&scene, x, y);
            let expected = match reference::closest_hit(&scene.objects, o, d) {
                Some((i, _)) => scene.materials[scene.objects[i].material as usize].color,
                None => scene.background,
            };
            if (film(&frame, x, y) - expected).abs().max_element() < 1e-3 {
                agree += 1;
            }
        }
    }
    assert!(
        agree as f64 >= 0.999 * total as f64,
        "{agree} of {total} pixels agree with the reference"
    );
}

/// Renderers of one kernel variant share the kernels the context compiled once, and render what
/// a renderer of their own would: the same bits. Another variant (here another accelerator)
/// gets kernels of its own.
#[test]
fn renderers_of_one_variant_share_their_kernels() {
    let Some(context) = common::context() else {
        return;
    };
    let scene = whitted(96, 54, 2);
    let renderer = |accel: &str| {
        let options = RenderOptions {
            accel: Some(luch::accel::AccelChoice::parse(accel).expect("accel")),
            ..Default::default()
        };
        luch::render::Renderer::new(&context, &scene, options).expect("renderer")
    };
    let first = renderer("bvh");
    let again = renderer("bvh");
    let grid = renderer("grid");
    assert!(first.shares_kernels(&again));
    assert!(!first.shares_kernels(&grid));
    let frames = [&first, &again, &grid].map(|r| r.render().expect("render"));
    assert_eq!(frames[0].film, frames[1].film);
    assert_eq!(frames[0].film, frames[2].film);
    // A renderer dropped leaves the kernels to the next one of its variant.
    drop((first, again));
    let later = renderer("bvh");
    assert!(later.shares_kernels(&renderer("bvh")));
    assert_eq!(later.render().expect("render").film, frames[0].film);
    common::assert_no_validation_messages(&context);
}
