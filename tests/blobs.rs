//! Blobs on the GPU against the exact f64 reference (src/shape/blob.rs, the piecewise quartic
//! solved piece by piece): closest hits of 10 000 rays per blob and placement — random, from
//! inside, axis-parallel and grazing — with every hit point on the iso-surface; rays across a
//! thin neck, where the field barely exceeds the threshold; and first-hit normals (−∇F).

mod common;

use common::geometry::{angle, par_map, ray_od, test_rays, undecidable, warp};
use glam::{Affine3A, DVec3, Vec3};
use luch::gpu::{HitItem, RayItem};
use luch::reference;
use luch::render::{RenderOptions, Renderer};
use luch::rng::Rng;
use luch::scene::{Object, Scene};
use luch::shape::{Blob, BlobComponent, Shape};

const RAYS: usize = 10_000;
/// Undecidable rays allowed per blob and placement: every 11th ray grazes on purpose.
const UNDECIDABLE_CAP: usize = RAYS * 6 / 100;
/// A GPU hit point's field may differ from the threshold by this fraction of it.
const FIELD_TOLERANCE: f64 = 1e-3;

fn blob(threshold: f32, components: &[(Vec3, f32, f32)]) -> Blob {
    Blob {
        threshold,
        components: components
            .iter()
            .map(|&(center, radius, strength)| BlobComponent {
                center,
                radius,
                strength,
            })
            .collect(),
    }
}

/// Two components at ±c on x, radius 1, strength 1, threshold 0.5: c² = 0.495 puts the field
/// at the midpoint 2 % above the threshold, a neck of radius √0.005 ≈ 0.07 between balls of
/// radius ≈ 0.54.
fn neck() -> Blob {
    let c = 0.495f32.sqrt();
    blob(
        0.5,
        &[
            (Vec3::new(-c, 0.0, 0.0), 1.0, 1.0),
            (Vec3::new(c, 0.0, 0.0), 1.0, 1.0),
        ],
    )
}

/// Blobs of two to six components, negative strengths among them.
fn blobs() -> Vec<(&'static str, Blob)> {
    let v = Vec3::new;
    vec![
        (
            "pair",
            blob(
                0.4,
                &[(v(-0.4, 0.0, 0.0), 0.9, 1.0), (v(0.5, 0.1, 0.0), 0.7, 0.8)],
            ),
        ),
        (
            "dented triple",
            blob(
                0.3,
                &[
                    (v(-0.3, 0.0, 0.0), 1.0, 1.0),
                    (v(0.4, 0.2, 0.1), 0.8, 0.9),
                    (v(0.0, 0.6, 0.3), 0.6, -0.9),
                ],
            ),
        ),
        (
            "six",
            blob(
                0.35,
                &[
                    (v(0.0, 0.0, 0.0), 0.8, 1.0),
                    (v(0.7, 0.0, 0.0), 0.6, 0.9),
                    (v(-0.6, 0.3, 0.0), 0.7, 1.2),
                    (v(0.0, 0.7, 0.2), 0.5, 0.8),
                    (v(0.1, -0.2, 0.6), 0.6, 1.0),
                    (v(0.3, 0.2, -0.3), 0.5, -0.7),
                ],
            ),
        ),
        ("neck", neck()),
    ]
}

/// The blob moved by `offset`: untransformed, its centres move; warped, its transform does.
fn placed(blob: &Blob, offset: Vec3, warped: bool) -> Object {
    let mut blob = blob.clone();
    let transform = if warped {
        Affine3A::from_translation(offset) * warp()
    } else {
        for c in &mut blob.components {
            c.center += offset;
        }
        Affine3A::IDENTITY
    };
    Object {
        shape: Shape::Blob(blob),
        transform,
        material: 0,
        motion: None,
    }
}

/// Every blob untransformed and warped, on a `blobs × 2` grid with the given spacing: one
/// scene, so that one renderer (one compile of the kernels) serves all.
fn placements(spacing: f32, row_spacing: f32) -> Vec<(String, Object)> {
    let blobs = blobs();
    let mut out = Vec::new();
    for (row, (placement, warped)) in [("untransformed", false), ("warped", true)]
        .into_iter()
        .enumerate()
    {
        for (column, (name, blob)) in blobs.iter().enumerate() {
            let offset = Vec3::new(
                (column as f32 - (blobs.len() - 1) as f32 / 2.0) * spacing,
                (0.5 - row as f32) * row_spacing,
                0.0,
            );
            out.push((format!("{name} {placement}"), placed(blob, offset, warped)));
        }
    }
    out
}

fn scene_of(objects: Vec<Object>) -> Scene {
    let mut scene = common::scene(
        "[camera]\nposition = [0.5, 1.5, 6]\nlook_at = [0, 0, 0]\nwidth = 96\nheight = 64\n\
         [materials.m]\n[[lights]]\nposition = [5, 8, 6]\n",
    );
    scene.objects = objects;
    scene
}

fn blob_of(object: &Object) -> &Blob {
    match &object.shape {
        Shape::Blob(b) => b,
        other => panic!("not a blob: {other:?}"),
    }
}

/// The f64 reference hit: (t, outward unit world normal).
fn reference_hit(object: &Object, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
    let (t, part) = reference::object_hit(object, o, d, 0.0, f64::INFINITY)?;
    Some((t, reference::world_normal(object, o + t * d, part)))
}

/// F at a world point, in f64.
fn field(object: &Object, p: DVec3) -> f64 {
    let inverse = glam::Mat4::from(object.transform).as_dmat4().inverse();
    blob_of(object).field(inverse.transform_point3(p))
}

/// What one check of GPU hits against the reference found.
#[derive(Default)]
struct Tally {
    hits: usize,
    skipped: usize,
    wrong: Vec<String>,
    /// Hits whose point, moved along the ray by 1 % of t, would fail the field check: the
    /// check can tell a point off the surface.
    sensitive: usize,
}

/// Compares GPU hits of rays meant for `object` (the `k`th object of the scene) with the
/// reference: hit or miss, t, and the field at the GPU's hit point.
fn check(object: &Object, k: usize, size: f64, rays: &[RayItem], hits: &[HitItem]) -> Tally {
    let threshold = blob_of(object).threshold as f64;
    let results = par_map(&rays.iter().zip(hits).collect::<Vec<_>>(), |(ray, hit)| {
        let (o, d) = ray_od(ray);
        if undecidable(|o, d| reference_hit(object, o, d), o, d, size) {
            return None;
        }
        let expected = reference_hit(object, o, d);
        Some(match expected {
            None if hit.t < 0.0 => (false, None, false),
            Some((t, _)) if hit.t >= 0.0 && hit.object == k as u32 => {
                let gpu_t = hit.t as f64;
                let off = (field(object, o + gpu_t * d) - threshold).abs();
                let moved = (field(object, o + 1.01 * t * d) - threshold).abs();
                let sensitive = moved > FIELD_TOLERANCE * threshold;
                let wrong = if (gpu_t - t).abs() > 1e-4 * t.max(1.0) {
                    Some(format!("t {gpu_t} vs {t}: {ray:?}"))
                } else if off > FIELD_TOLERANCE * threshold {
                    Some(format!(
                        "F − threshold = {off:e} at the GPU's t {gpu_t} (reference {t}): {ray:?}"
                    ))
                } else {
                    None
                };
                (true, wrong, sensitive)
            }
            expected => (
                false,
                Some(format!(
                    "GPU t {} on object {} vs reference {:?}: {ray:?}",
                    hit.t,
                    hit.object,
                    expected.map(|e| e.0)
                )),
                false,
            ),
        })
    });
    let mut tally = Tally::default();
    for r in results {
        let Some((hit, wrong, sensitive)) = r else {
            tally.skipped += 1;
            continue;
        };
        tally.hits += hit as usize;
        tally.sensitive += sensitive as usize;
        tally.wrong.extend(wrong);
    }
    tally
}

/// Closest hits of 10 000 rays per blob and placement against the reference, and every GPU hit
/// point's field within 1e-3 of the threshold (relative), and the occlusion query's answer.
/// Each ray's tmax keeps it from the other blobs.
#[test]
fn closest_hits_match_the_reference_and_lie_on_the_iso_surface() {
    let Some(context) = common::context() else {
        return;
    };
    let configurations = placements(30.0, 30.0);
    let scene = scene_of(configurations.iter().map(|c| c.1.clone()).collect());
    let mut rng = Rng::seeded(0xb10b);
    let mut rays = Vec::new();
    let mut sizes = Vec::new();
    for (k, (_, object)) in configurations.iter().enumerate() {
        let (lo, hi) = scene.object_bounds(k).expect("bounded blob");
        let size = (hi - lo).length();
        // Origins lie within 2.5 sizes of the blob's centre, so every hit within 3.
        rays.extend(
            test_rays(&mut rng, RAYS, (lo, hi), |o, d| reference_hit(object, o, d))
                .into_iter()
                .map(|r| RayItem {
                    tmax: 3.1 * size,
                    ..r
                }),
        );
        sizes.push(size as f64);
    }
    let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
    let hits = renderer.intersect(&rays, false).expect("intersect");
    let occluded = renderer.intersect(&rays, true).expect("any hit");
    common::assert_no_validation_messages(&context);
    let (mut report, mut failures) = (Vec::new(), Vec::new());
    for (k, (name, object)) in configurations.iter().enumerate() {
        let range = k * RAYS..(k + 1) * RAYS;
        let tally = check(
            object,
            k,
            sizes[k],
            &rays[range.clone()],
            &hits[range.clone()],
        );
        // The occlusion query answers whether anything lies before tmax.
        let wrong_occlusion = par_map(&rays[range.clone()], |ray| {
            let (o, d) = ray_od(ray);
            (!undecidable(|o, d| reference_hit(object, o, d), o, d, sizes[k]))
                .then(|| reference_hit(object, o, d).is_some())
        })
        .iter()
        .zip(&occluded[range])
        .filter(|(expected, any)| expected.is_some_and(|e| e != (any.t >= 0.0)))
        .count();
        if wrong_occlusion > 0 {
            failures.push(format!(
                "{name}: {wrong_occlusion} rays' occlusion is wrong"
            ));
        }
        report.push(format!(
            "{name}: {} hits, {} undecidable, {} wrong",
            tally.hits,
            tally.skipped,
            tally.wrong.len()
        ));
        if !tally.wrong.is_empty() {
            failures.push(format!(
                "{name}: {} of {RAYS} rays disagree with the reference, e.g.\n{}",
                tally.wrong.len(),
                tally.wrong[..tally.wrong.len().min(4)].join("\n")
            ));
        }
        if tally.skipped > UNDECIDABLE_CAP {
            failures.push(format!(
                "{name}: {} undecidable rays (cap {UNDECIDABLE_CAP})",
                tally.skipped
            ));
        }
        if tally.hits < RAYS / 20 {
            failures.push(format!("{name}: only {} hits", tally.hits));
        }
        if tally.sensitive * 2 < tally.hits {
            failures.push(format!(
                "{name}: the field check would miss a 1 % error in t on {} of {} hits",
                tally.hits - tally.sensitive,
                tally.hits
            ));
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Rays across the thin neck, untransformed and warped: perpendicular to the axis (tilted a
/// little), through points within twice the neck's radius of its middle; about half pass
/// through the neck and must hit where the reference does, the rest must miss it.
#[test]
fn rays_across_a_thin_neck_hit_where_the_reference_does() {
    let Some(context) = common::context() else {
        return;
    };
    const NECK_RAYS: usize = 4000;
    let neck_radius = 0.005f64.sqrt();
    let objects = vec![
        placed(&neck(), Vec3::new(-15.0, 0.0, 0.0), false),
        placed(&neck(), Vec3::new(15.0, 0.0, 0.0), true),
    ];
    let scene = scene_of(objects.clone());
    let mut rng = Rng::seeded(0x4ec6);
    let mut rays = Vec::new();
    for object in &objects {
        let to_world = glam::DAffine3::from_mat4(glam::Mat4::from(object.transform).as_dmat4());
        let offset = blob_of(object).components[0].center.as_dvec3()
            - DVec3::new(-(0.495f64.sqrt()), 0.0, 0.0);
        for _ in 0..NECK_RAYS {
            // In the blob's own frame: a point near the neck's middle, a direction across it.
            let phi = rng.range(0.0, std::f32::consts::TAU) as f64;
            let across = DVec3::new(0.0, phi.cos(), phi.sin());
            let side = DVec3::new(0.0, -phi.sin(), phi.cos());
            let p = offset
                + DVec3::X * rng.range(-0.05, 0.05) as f64
                + side * (2.0 * neck_radius * rng.range(-1.0, 1.0) as f64);
            let d = (across + DVec3::X * rng.range(-0.1, 0.1) as f64).normalize();
            let (pw, dw) = (to_world.transform_point3(p), to_world.transform_vector3(d));
            let origin = pw - 3.0 * dw;
            rays.push(RayItem {
                tmax: 6.0,
                ..RayItem::new(origin.as_vec3().to_array(), dw.as_vec3().to_array())
            });
        }
    }
    let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
    let hits = renderer.intersect(&rays, false).expect("intersect");
    common::assert_no_validation_messages(&context);
    for (k, object) in objects.iter().enumerate() {
        let range = k * NECK_RAYS..(k + 1) * NECK_RAYS;
        let tally = check(object, k, 2.0, &rays[range.clone()], &hits[range]);
        let compared = NECK_RAYS - tally.skipped;
        assert!(
            tally.wrong.is_empty(),
            "neck {k}: {} of {compared} rays disagree with the reference, e.g.\n{}",
            tally.wrong.len(),
            tally.wrong[..tally.wrong.len().min(4)].join("\n")
        );
        assert!(
            tally.hits * 4 > compared && (compared - tally.hits) * 4 > compared,
            "neck {k}: {} of {compared} rays hit",
            tally.hits
        );
        assert!(
            tally.skipped * 10 < NECK_RAYS,
            "neck {k}: {} undecidable rays",
            tally.skipped
        );
    }
}

/// First-hit normals of one rendered view of every blob and placement against the reference's
/// −∇F, normalised.
#[test]
fn first_hit_normals_match_the_reference() {
    let Some(context) = common::context() else {
        return;
    };
    let configurations = placements(4.5, 4.0);
    let mut scene = scene_of(configurations.iter().map(|c| c.1.clone()).collect());
    scene.camera.position = Vec3::new(0.0, 1.0, 14.0);
    scene.camera.fov_degrees = 40.0;
    (scene.camera.width, scene.camera.height) = (224, 128);
    let sizes: Vec<f64> = (0..configurations.len())
        .map(|k| {
            let (lo, hi) = scene.object_bounds(k).expect("bounded blob");
            (hi - lo).length() as f64
        })
        .collect();
    let renderer = Renderer::new(
        &context,
        &scene,
        RenderOptions {
            aov: true,
            ..Default::default()
        },
    )
    .expect("renderer");
    let frame = renderer.render().expect("render");
    let rays = renderer.camera_rays().expect("camera rays");
    common::assert_no_validation_messages(&context);
    let aov = frame.aov.expect("AOVs");
    let pixels: Vec<_> = rays.iter().zip(&aov).collect();
    // Per pixel: the blob it sees and the normal's angle from the reference's, when decidable.
    let checked = par_map(&pixels, |(ray, pixel)| {
        let (o, d) = ray_od(ray);
        let seen: Vec<usize> = (0..configurations.len())
            .filter(|&k| reference_hit(&configurations[k].1, o, d).is_some())
            .collect();
        let &[k] = &seen[..] else {
            return None;
        };
        let object = &configurations[k].1;
        if pixel.albedo[3] != 1.0 || undecidable(|o, d| reference_hit(object, o, d), o, d, sizes[k])
        {
            return None;
        }
        let (_, n) = reference_hit(object, o, d)?;
        let facing = if n.dot(d) > 0.0 { -n } else { n };
        let gpu = Vec3::new(
            pixel.normal_depth[0],
            pixel.normal_depth[1],
            pixel.normal_depth[2],
        );
        Some((k, angle(gpu.as_dvec3().normalize(), facing)))
    });
    let mut failures = Vec::new();
    for (k, (name, _)) in configurations.iter().enumerate() {
        let angles: Vec<f64> = checked
            .iter()
            .flatten()
            .filter(|c| c.0 == k)
            .map(|c| c.1)
            .collect();
        let worst = angles.iter().copied().fold(0.0, f64::max);
        if angles.len() < 100 {
            failures.push(format!("{name}: only {} pixels compared", angles.len()));
        }
        if worst > 1e-3 {
            failures.push(format!("{name}: a normal is {worst} rad off the reference"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
