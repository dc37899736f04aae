//! Motion blur on the GPU: objects moving by `motion` over the camera's shutter, each camera
//! sample at its own time (glsl/common/random.glsl `sample_time`, `luch::sampling::random4` on
//! the CPU). At one sample per pixel every pixel sees the scene at one random time, so coverage
//! is measured over many pixels: streak lengths by the moments of the coverage along x, and
//! pixel by pixel against the exact (f64) reference of the scene as it stands at each pixel's
//! time (`Scene::at_time`), which also checks that the top grid's swept bounds lose no hit.
//!
//! Tolerances set on lavapipe (Mesa, LLVM, 2 cores).

mod common;

use std::path::Path;

use glam::DVec3;
use luch::gpu::DIM_TIME;
use luch::render::{Frame, RenderOptions, Renderer};
use luch::scene::Scene;

/// A camera on +z, 10 units from the origin, at which 1 scene unit is `PX_PER_UNIT` pixels
/// horizontally (horizontal fov with tan(half) = (W/2)/(10·PX_PER_UNIT)).
const W: u32 = 200;
const H: u32 = 128;
const PX_PER_UNIT: f64 = 20.0;

fn camera(shutter: [f32; 2], width: u32, height: u32) -> String {
    let fov = 2.0
        * ((width as f64 / 2.0) / (10.0 * PX_PER_UNIT))
            .atan()
            .to_degrees();
    format!(
        "[camera]\nposition = [0, 0, 10]\nlook_at = [0, 0, 0]\nfov = {fov}\nfov_axis = \"horizontal\"\n\
         width = {width}\nheight = {height}\nshutter = [{}, {}]\n\n[render]\nmax_depth = 0\n\n\
         [[lights]]\nposition = [0, 0, 20]\n\n",
        shutter[0], shutter[1]
    )
}

/// The frame (with AOVs) and the GPU's own camera rays.
fn render(scene: &Scene) -> Option<(Frame, Vec<luch::gpu::RayItem>)> {
    let context = common::context()?;
    let options = RenderOptions {
        aov: true,
        ..Default::default()
    };
    let renderer = Renderer::new(&context, scene, options).expect("renderer");
    let rays = renderer.camera_rays().expect("camera rays");
    let frame = renderer.render().expect("render");
    common::assert_no_validation_messages(&context);
    Some((frame, rays))
}

/// Whether each pixel's camera ray hit something (the AOV albedo's w).
fn coverage(frame: &Frame) -> Vec<bool> {
    frame
        .aov
        .as_ref()
        .expect("aov")
        .iter()
        .map(|p| p.albedo[3] > 0.5)
        .collect()
}

/// The time of pixel (x, y)'s one sample, as `sample_time` draws it.
fn pixel_time(scene: &Scene, x: u32, y: u32) -> f64 {
    let [open, close] = scene.camera.shutter.map(f64::from);
    if close <= open {
        return open;
    }
    let seed = scene.render.sampling.seed;
    let r = luch::sampling::random4([x, y], 0, 0, DIM_TIME, seed)[0] as f64;
    open + (close - open) * r
}

/// Per column, the fraction of the rows covered.
fn column_coverage(covered: &[bool], width: u32) -> Vec<f64> {
    let height = covered.len() / width as usize;
    (0..width as usize)
        .map(|x| {
            (0..height)
                .filter(|&y| covered[y * width as usize + x])
                .count() as f64
        })
        .map(|n| n / height as f64)
        .collect()
}

/// Mean and standard deviation (pixels, at column centres) of a coverage profile, and its
/// integral (covered pixels per row).
fn moments(profile: &[f64]) -> (f64, f64, f64) {
    let total: f64 = profile.iter().sum();
    let mean = profile
        .iter()
        .enumerate()
        .map(|(x, c)| (x as f64 + 0.5) * c)
        .sum::<f64>()
        / total;
    let var = profile
        .iter()
        .enumerate()
        .map(|(x, c)| (x as f64 + 0.5 - mean).powi(2) * c)
        .sum::<f64>()
        / total;
    (mean, var.sqrt(), total)
}

/// A tall thin bar (0.5 wide, the whole image high) starting at x = `x0`, moving by `dx`.
fn moving_bar(shutter: [f32; 2], x0: f32, dx: f32) -> Scene {
    common::scene(&format!(
        "{}[[objects]]\ntype = \"box\"\nmin = [-0.25, -10, -0.05]\nmax = [0.25, 10, 0.05]\n\
         translate = [{x0}, 0, 0]\nmotion = {{ translate = [{dx}, 0, 0] }}\n",
        camera(shutter, W, H)
    ))
}

/// Image column (continuous, 0 at the left edge) of world x at depth 0.
fn column_of(x: f64) -> f64 {
    W as f64 / 2.0 + x * PX_PER_UNIT
}

#[test]
fn streak_length_is_velocity_times_shutter() {
    let width_px = 0.5 * PX_PER_UNIT;
    for (shutter, x0, dx) in [([0.0, 1.0], -2.0, 4.0), ([0.25, 0.75], -1.0, 4.0)] {
        let scene = moving_bar(shutter, x0, dx);
        let Some((frame, _)) = render(&scene) else {
            return;
        };
        let profile = column_coverage(&coverage(&frame), W);
        let (mean, std, total) = moments(&profile);
        // The bar's centre is uniform over the swept stretch: the coverage is that uniform
        // distribution convolved with the bar's width.
        let (t0, t1) = (shutter[0] as f64, shutter[1] as f64);
        let length = dx as f64 * (t1 - t0) * PX_PER_UNIT;
        let expected_mean = column_of(x0 as f64 + dx as f64 * (t0 + t1) / 2.0);
        let expected_std = ((length * length + width_px * width_px) / 12.0).sqrt();
        // Columns covered in at least 2% of the rows: the streak, from the bar's left edge at
        // the opening to its right edge at the closing.
        let covered: Vec<usize> = (0..W as usize).filter(|&x| profile[x] > 0.02).collect();
        let extent = (covered.last().unwrap() - covered.first().unwrap() + 1) as f64;
        let expected_extent = length + width_px;
        eprintln!(
            "shutter {shutter:?}: mean {mean:.2} (expected {expected_mean:.2}), std {std:.2} \
             ({expected_std:.2}), extent {extent} ({expected_extent}), width {total:.2} ({width_px})"
        );
        // Each pixel's time is one random draw: over W·H pixels the mean and spread carry
        // sampling noise of well under a pixel.
        assert!((mean - expected_mean).abs() < 1.0, "mean {mean}");
        assert!(
            (std - expected_std).abs() < 0.04 * expected_std,
            "std {std}"
        );
        assert!((extent - expected_extent).abs() <= 3.0, "extent {extent}");
        // The bar covers its own width at every time.
        assert!((total - width_px).abs() < 0.05 * width_px, "width {total}");
    }
}

#[test]
fn zero_shutter_is_sharp_at_its_time() {
    // At shutter [0.5, 0.5] the bar from x = -3, moving by 4, stands sharp at x = -1.
    let moving = moving_bar([0.5, 0.5], -3.0, 4.0);
    let still = common::scene(&format!(
        "{}[[objects]]\ntype = \"box\"\nmin = [-0.25, -10, -0.05]\nmax = [0.25, 10, 0.05]\n\
         translate = [-1, 0, 0]\n",
        camera([0.5, 0.5], W, H)
    ));
    let (Some((moving, _)), Some((still, _))) = (render(&moving), render(&still)) else {
        return;
    };
    let (a, b) = (coverage(&moving), coverage(&still));
    let profile = column_coverage(&a, W);
    let covered: Vec<usize> = (0..W as usize).filter(|&x| profile[x] > 0.0).collect();
    eprintln!(
        "covered columns {:?}..={:?} (expected 75..=84)",
        covered.first(),
        covered.last()
    );
    assert_eq!(a, b, "coverage differs from the bar standing at x = -1");
    assert!(profile.iter().all(|&c| c == 0.0 || c == 1.0), "blurred");
    assert_eq!((covered[0], *covered.last().unwrap()), (75, 84));
    for (p, q) in moving.film.iter().zip(&still.film) {
        for c in 0..3 {
            assert!((p[c] - q[c]).abs() < 1e-3, "film {p:?} vs {q:?}");
        }
    }
}

/// How the GPU's coverage and depths compare with the f64 reference of the scene at each
/// pixel's time.
#[derive(Debug, Default)]
struct Agreement {
    gpu_hits: usize,
    reference_hits: usize,
    /// Pixels hit by one and missed by the other.
    coverage_differs: usize,
    /// Pixels both hit at depths more than 1e-3 (relative) apart.
    depth_differs: usize,
    /// Pixels where the f32 mirror of the kernels, over the packed geometry at the pixel's time
    /// (`SceneGeometry::at_time`), hits or misses otherwise than the GPU, or at another depth.
    mirror_differs: usize,
}

fn agreement(scene: &Scene, frame: &Frame, rays: &[luch::gpu::RayItem]) -> Agreement {
    let aov = frame.aov.as_ref().expect("aov");
    let geometry =
        luch::render::geometry::build(scene, luch::accel::DEFAULT_DENSITY, Default::default());
    let mut a = Agreement::default();
    for y in 0..scene.camera.height {
        for x in 0..scene.camera.width {
            let i = (y * scene.camera.width + x) as usize;
            let ray = &rays[i];
            let at = scene.at_time(pixel_time(scene, x, y) as f32);
            let o = DVec3::from(ray.origin.map(f64::from));
            let d = DVec3::from(ray.direction.map(f64::from));
            let reference = luch::reference::scene_closest_hit(&at, o, d, f64::INFINITY);
            let gpu = (aov[i].albedo[3] > 0.5).then_some(aov[i].normal_depth[3] as f64);
            let (mirror, _) = luch::reference::mirror::scene_closest(
                &geometry.at_time(pixel_time(scene, x, y) as f32),
                ray.origin,
                ray.direction,
                ray.tmax,
            );
            a.mirror_differs += match (gpu, mirror) {
                (Some(t), Some(m)) => ((t - m.t as f64).abs() > 1e-4 * t) as usize,
                (None, None) => 0,
                _ => 1,
            };
            a.gpu_hits += gpu.is_some() as usize;
            a.reference_hits += reference.is_some() as usize;
            match (gpu, reference) {
                (Some(t), Some(r)) if (t - r.t).abs() > 1e-3 * r.t => a.depth_differs += 1,
                (Some(_), None) | (None, Some(_)) => a.coverage_differs += 1,
                _ => {}
            }
        }
    }
    a
}

#[track_caller]
fn assert_agrees(name: &str, scene: &Scene) -> Option<Agreement> {
    let (frame, rays) = render(scene)?;
    let a = agreement(scene, &frame, &rays);
    eprintln!("{name}: {a:?}");
    let pixels = (scene.camera.width * scene.camera.height) as usize;
    // Only rays grazing a silhouette may fall on the other side of it in f32.
    assert!(
        a.coverage_differs * 1000 <= pixels,
        "{name}: {a:?} over {pixels} pixels"
    );
    assert!(a.depth_differs * 1000 <= pixels, "{name}: {a:?}");
    assert!(a.mirror_differs * 1000 <= pixels, "{name}: {a:?}");
    Some(a)
}

#[test]
fn spinning_box_covers_its_angular_sweep() {
    // A propeller: a 4 × 0.2 plate about the view axis, turning 90° over the shutter.
    let scene = common::scene(&format!(
        "{}[[objects]]\ntype = \"box\"\nmin = [-2, -0.1, -0.05]\nmax = [2, 0.1, 0.05]\n\
         motion = {{ rotate = {{ axis = [0, 0, 1], degrees = 90 }} }}\n",
        camera([0.0, 1.0], 128, 128)
    ));
    let Some((frame, rays)) = render(&scene) else {
        return;
    };
    let a = agreement(&scene, &frame, &rays);
    eprintln!("spinning box: {a:?}");
    assert!(
        a.coverage_differs <= 16 && a.depth_differs <= 16 && a.mirror_differs <= 16,
        "{a:?}"
    );
    let covered = coverage(&frame);
    // Hits per 10° bin of the polar angle, over the ring 0.8 to 1.8 units from the axis.
    let mut bins = [0usize; 36];
    for y in 0..128u32 {
        for x in 0..128u32 {
            let (u, v) = (
                (x as f64 + 0.5 - 64.0) / PX_PER_UNIT,
                (64.0 - y as f64 - 0.5) / PX_PER_UNIT,
            );
            let r = (u * u + v * v).sqrt();
            if (0.8..1.8).contains(&r) && covered[(y * 128 + x) as usize] {
                let angle = v.atan2(u).to_degrees().rem_euclid(360.0);
                bins[(angle / 10.0) as usize] += 1;
            }
        }
    }
    eprintln!("hits per 10° bin: {bins:?}");
    // The plate sweeps 0° to 90° and, its other half, 180° to 270°; its half-width (0.1)
    // reaches at most 7.2° past the sweep at 0.8 units.
    for (bin, &n) in bins.iter().enumerate() {
        let swept = bin < 9 || (18..27).contains(&bin);
        let margin = matches!(bin, 9 | 17 | 27 | 35);
        if swept {
            // About 9 hits expected per bin (a pixel at r is covered a fraction 0.127/r of the
            // time); one random time per pixel makes that a Poisson count.
            assert!(n >= 1, "bin {bin} ({}°): {n} hits", bin * 10);
        } else if !margin {
            assert_eq!(n, 0, "bin {bin} ({}°) is outside the sweep", bin * 10);
        }
    }
}

#[test]
fn fast_object_is_hit_outside_its_time_zero_cells() {
    // Forty static spheres behind make the top grid fine; a small sphere crosses the whole
    // image (12 units, far beyond its time-0 cells) during the shutter.
    let mut text = camera([0.0, 1.0], 160, 48);
    for k in 0..40 {
        text += &format!(
            "[[objects]]\ntype = \"sphere\"\ncenter = [{}, -1, -2]\nradius = 0.08\n",
            -4.0 + 0.2 * k as f64
        );
    }
    text += "[[objects]]\ntype = \"sphere\"\ncenter = [-6, 0.3, 0]\nradius = 0.4\n\
             motion = { translate = [12, 0, 0] }\n";
    let scene = common::scene(&text);
    let Some(a) = assert_agrees("fast sphere", &scene) else {
        return;
    };
    // The moving sphere's hits spread over the whole width: far more than its time-0 disk.
    assert!(a.reference_hits > 100, "{a:?}");
}

/// An octahedron, 1 unit from its centre to each vertex.
const OCTAHEDRON: &str = "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n\
    f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";

#[test]
fn every_kind_moves_as_the_reference_says() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("motion_blur");
    std::fs::create_dir_all(&dir).expect("temp dir");
    std::fs::write(dir.join("octahedron.obj"), OCTAHEDRON).expect("write obj");
    let text = format!(
        "{}{}",
        camera([0.0, 1.0], 128, 80),
        r#"
[[objects]]
type = "mesh"
path = "octahedron.obj"
scale = 0.6
translate = [-3, 1.2, 0]
motion = { translate = [1, -0.5, 0], rotate = { axis = [0, 1, 1], degrees = 60 } }

[[objects]]
type = "csg"
operation = "difference"
translate = [0, 1.2, 0]
rotate = { axis = [1, 0, 0], degrees = 20 }
motion = { translate = [0.8, 0, 0], rotate = { axis = [0, 0, 1], degrees = 45 } }
children = [
  { type = "box", min = [-0.6, -0.6, -0.6], max = [0.6, 0.6, 0.6] },
  { type = "cylinder", base = [0, 0, -1], cap = [0, 0, 1], radius = 0.35 },
]

[[objects]]
type = "blob"
threshold = 0.5
translate = [3, 1.2, 0]
motion = { translate = [-0.5, 0.5, 0], rotate = { axis = [0, 0, 1], degrees = 90 } }
components = [ { center = [-0.4, 0, 0], radius = 0.8, strength = 1 }, { center = [0.4, 0, 0], radius = 0.8, strength = 1 } ]

[[objects]]
type = "triangle"
vertices = [[-3.5, -1.8, 0], [-2.5, -1.8, 0], [-3, -0.8, 0]]
motion = { translate = [0, 0.5, 0], rotate = { axis = [0, 1, 0], degrees = 60 } }

[[objects]]
type = "sphere"
center = [0, -1.3, 0]
radius = 0.4
motion = { rotate = { axis = [0, 0, 1], degrees = -30 } }

[[objects]]
type = "torus"
major_radius = 0.5
minor_radius = 0.15
translate = [3, -1.3, 0]
rotate = { axis = [1, 0, 0], degrees = 60 }
motion = { rotate = { axis = [0, 1, 0], degrees = 180 } }

[[objects]]
type = "plane"
point = [0, 0, -3]
normal = [0, 0, 1]
motion = { rotate = { axis = [0, 1, 0], degrees = 60 } }
"#
    );
    let scene = Scene::from_toml(&text, &dir.join("scene.toml")).expect("scene");
    assert_agrees("every kind", &scene);
}
