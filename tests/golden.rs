//! Golden images: the showcase scenes rendered at 160×90 and compared with the PNGs in
//! `tests/data/golden/`, in the manner of wgpu's example tests.
//!
//! Each golden is compared in 8-bit sRGB: a pixel is *off* when one of its channels differs from
//! the golden by more than the tolerance's `threshold`, and the comparison fails when more than
//! `max_off` of the pixels are off. Tolerances are per device (keyed by the Vulkan device name
//! the context reports) and each names the device that set it; a device without an entry uses
//! the golden's `DEFAULT` tolerance, which is meant to absorb another driver's rounding.
//!
//! When a comparison fails, the render and an amplified difference (|Δ| × 8 per channel) are
//! written to `target/tmp/golden/<name>-actual.png` and `<name>-diff.png`, and the panic message
//! says where.
//!
//! Sensitivity is proven on every run: each golden scene is rendered again with every material's
//! Phong exponent (`shininess`) multiplied by 1.1, and again with every material's
//! `reflectivity` multiplied by 1.1, and both perturbed renders must fail the comparison, with
//! the device's tolerance and with the default one. The shading change a 10 % edit makes is what
//! the tolerances are chosen against; the numbers are printed with `--nocapture`.
//!
//! To (re)generate the goldens after an intended change of the pictures:
//!
//! ```text
//! LUCH_UPDATE_GOLDEN=1 cargo test --release --test golden
//! ```
//!
//! which writes `tests/data/golden/<name>.png` instead of comparing (the perturbation checks
//! still run against the new images). Look at the new pictures before committing them.

mod common;

use std::path::{Path, PathBuf};

use luch::render::RenderOptions;
use luch::scene::Scene;

/// Size of every golden render.
const WIDTH: u32 = 160;
const HEIGHT: u32 = 90;

/// The device key of the tolerance used by devices without an entry of their own.
const DEFAULT: &str = "default";

/// How far a render may be from its golden.
#[derive(Clone, Copy, Debug)]
struct Tolerance {
    /// A pixel is off when one of its channels differs by more than this (8-bit sRGB levels).
    threshold: u8,
    /// Largest fraction of off pixels that still passes.
    max_off: f64,
}

/// One row of the tolerance table.
struct Entry {
    golden: &'static str,
    /// The Vulkan device name, or [`DEFAULT`].
    device: &'static str,
    tolerance: Tolerance,
    /// The device (and driver) on which the tolerance was set.
    set_on: &'static str,
}

const LLVMPIPE: &str = "llvmpipe (LLVM 15.0.6, 256 bits)";
const SET_ON_LAVAPIPE: &str = "llvmpipe (LLVM 15.0.6, 256 bits), Mesa 22.3.6";

const fn entry(golden: &'static str, device: &'static str, threshold: u8, max_off: f64) -> Entry {
    Entry {
        golden,
        device,
        tolerance: Tolerance { threshold, max_off },
        set_on: SET_ON_LAVAPIPE,
    }
}

/// Lavapipe renders the same bits every run; its own tolerance (any difference at all on at most
/// 0.1 % of the pixels) only allows for another LLVM or Mesa build of the same name. The default
/// tolerances (±1 level everywhere, larger differences on a small fraction of pixels, for another
/// driver's rounding and the odd silhouette pixel that flips) were set on lavapipe at about half
/// the off fraction of the weaker 10 % perturbation, which is always the shininess one.
///
/// Measured on llvmpipe (LLVM 15.0.6, 256 bits), Mesa 22.3.6, pixels of 14 400 off by more than
/// 0 / 1 levels:
///
/// | golden  | shininess × 1.1 | reflectivity × 1.1 |
/// |---------|-----------------|--------------------|
/// | whitted | 395 / 92        | 2181 / 2065        |
/// | lenses  | 251 / 96        | 6704 / 6275        |
/// | bunny   | 652 / 150       | 1995 / 1760        |
/// | dragon  | 390 / 137       | 2922 / 1283        |
///
/// so the lavapipe tolerance (14 pixels over 0) and the defaults (43 to 72 pixels over 1) fail
/// both perturbations of every golden; `check` asserts that on every run.
const TOLERANCES: &[Entry] = &[
    entry("whitted", LLVMPIPE, 0, 0.001),
    entry("whitted", DEFAULT, 1, 0.003),
    entry("lenses", LLVMPIPE, 0, 0.001),
    entry("lenses", DEFAULT, 1, 0.003),
    entry("bunny", LLVMPIPE, 0, 0.001),
    entry("bunny", DEFAULT, 1, 0.005),
    entry("dragon", LLVMPIPE, 0, 0.001),
    entry("dragon", DEFAULT, 1, 0.0045),
];

/// The tolerance row for `golden` on `device`: its own, or the default.
fn tolerance(golden: &str, device: &str) -> &'static Entry {
    let find = |key: &str| {
        TOLERANCES
            .iter()
            .find(|e| e.golden == golden && e.device == key)
    };
    find(device)
        .or_else(|| find(DEFAULT))
        .unwrap_or_else(|| panic!("no tolerance for golden {golden:?}"))
}

/// How a render differs from its golden.
struct Comparison {
    /// `histogram[d]`: pixels whose largest channel difference is `d`.
    histogram: [usize; 256],
    pixels: usize,
}

impl Comparison {
    fn new(actual: &image::RgbImage, golden: &image::RgbImage) -> Comparison {
        let mut histogram = [0; 256];
        for (a, g) in actual.pixels().zip(golden.pixels()) {
            let d = (0..3).map(|c| a[c].abs_diff(g[c])).max().unwrap();
            histogram[d as usize] += 1;
        }
        Comparison {
            histogram,
            pixels: (actual.width() * actual.height()) as usize,
        }
    }

    /// Pixels with a channel off by more than `threshold`.
    fn off(&self, threshold: u8) -> usize {
        self.histogram[threshold as usize + 1..].iter().sum()
    }

    fn off_fraction(&self, threshold: u8) -> f64 {
        self.off(threshold) as f64 / self.pixels as f64
    }

    fn max(&self) -> usize {
        self.histogram.iter().rposition(|&n| n > 0).unwrap_or(0)
    }

    fn passes(&self, t: Tolerance) -> bool {
        self.off_fraction(t.threshold) <= t.max_off
    }

    fn describe(&self, t: Tolerance) -> String {
        format!(
            "{} of {} pixels ({:.3} %) off by more than {} (allowed {:.3} %), largest difference {}",
            self.off(t.threshold),
            self.pixels,
            100.0 * self.off_fraction(t.threshold),
            t.threshold,
            100.0 * t.max_off,
            self.max()
        )
    }
}

fn manifest_path(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

fn golden_path(name: &str) -> PathBuf {
    manifest_path(&format!("tests/data/golden/{name}.png"))
}

/// Where failed comparisons leave their pictures.
fn failure_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("golden")
}

fn updating() -> bool {
    std::env::var_os("LUCH_UPDATE_GOLDEN").is_some_and(|v| !v.is_empty() && v != "0")
}

fn load(name: &str) -> Scene {
    let path = manifest_path(&format!("scenes/{name}.toml"));
    let mut scene = Scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    scene.camera.width = WIDTH;
    scene.camera.height = HEIGHT;
    scene
}

fn render(context: &std::sync::Arc<luch::vk::Context>, scene: &Scene) -> image::RgbImage {
    let frame = common::render(context, scene, RenderOptions::default());
    let rgb = frame
        .rgba8
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    image::RgbImage::from_raw(frame.width, frame.height, rgb).expect("frame size")
}

/// |actual − golden| per channel, times 8.
fn diff_image(actual: &image::RgbImage, golden: &image::RgbImage) -> image::RgbImage {
    image::RgbImage::from_fn(actual.width(), actual.height(), |x, y| {
        let (a, g) = (actual.get_pixel(x, y), golden.get_pixel(x, y));
        image::Rgb([0, 1, 2].map(|c| a[c].abs_diff(g[c]).saturating_mul(8)))
    })
}

/// Renders the golden `name`, compares it (or writes it when updating), and checks that the
/// 10 % perturbations of shininess and reflectivity fail the comparison.
fn check(name: &str) {
    let Some(context) = common::context() else {
        return;
    };
    let device = context.info.name.clone();
    let entry = tolerance(name, &device);
    let default = tolerance(name, DEFAULT).tolerance;
    let scene = load(name);
    assert!(
        scene.materials.iter().any(|m| m.reflectivity > 0.0)
            && scene
                .materials
                .iter()
                .any(|m| m.specular > 0.0 && m.shininess > 0.0),
        "golden {name}: the scene needs a reflective and a specular material"
    );
    let actual = render(&context, &scene);
    let path = golden_path(name);

    if updating() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        actual
            .save(&path)
            .unwrap_or_else(|e| panic!("write {}: {e}", path.display()));
        eprintln!("golden {name}: wrote {}", path.display());
    }
    let golden = image::open(&path)
        .unwrap_or_else(|e| {
            panic!(
                "golden {name}: cannot read {} ({e}); generate it with \
                 LUCH_UPDATE_GOLDEN=1 cargo test --release --test golden",
                path.display()
            )
        })
        .to_rgb8();
    assert_eq!(
        golden.dimensions(),
        (WIDTH, HEIGHT),
        "golden {name}: {} has the wrong size",
        path.display()
    );

    let comparison = Comparison::new(&actual, &golden);
    if !comparison.passes(entry.tolerance) {
        let dir = failure_dir();
        std::fs::create_dir_all(&dir).unwrap();
        let actual_path = dir.join(format!("{name}-actual.png"));
        let diff_path = dir.join(format!("{name}-diff.png"));
        actual.save(&actual_path).unwrap();
        diff_image(&actual, &golden).save(&diff_path).unwrap();
        panic!(
            "golden {name} on {device}: {} (tolerance for {:?}, set on {}); wrote {} and {}",
            comparison.describe(entry.tolerance),
            entry.device,
            entry.set_on,
            actual_path.display(),
            diff_path.display()
        );
    }
    eprintln!(
        "golden {name} on {device}: {}",
        comparison.describe(entry.tolerance)
    );

    // Sensitivity: 10 % more shininess, or 10 % more reflectivity, must not pass.
    type Perturbation = fn(&mut luch::scene::Material);
    let perturbations: [(&str, Perturbation); 2] = [
        ("shininess × 1.1", |m| m.shininess *= 1.1),
        ("reflectivity × 1.1", |m| {
            m.reflectivity = (m.reflectivity * 1.1).min(1.0)
        }),
    ];
    let mut too_loose = Vec::new();
    for (what, perturb) in perturbations {
        let mut perturbed = scene.clone();
        perturbed.materials.iter_mut().for_each(perturb);
        let image = render(&context, &perturbed);
        let c = Comparison::new(&image, &golden);
        for (which, t) in [("the device's", entry.tolerance), ("the default", default)] {
            let result = c.describe(t);
            eprintln!("golden {name}, {what}, {which} tolerance: {result}");
            if c.passes(t) {
                too_loose.push(format!("{what} passes {which} tolerance {t:?}: {result}"));
            }
        }
    }
    assert!(
        too_loose.is_empty(),
        "golden {name}: a tolerance is too loose to notice a 10 % change:\n{}",
        too_loose.join("\n")
    );
}

#[test]
fn whitted() {
    check("whitted");
}

#[test]
fn lenses() {
    check("lenses");
}

#[test]
fn bunny() {
    check("bunny");
}

#[test]
fn dragon() {
    check("dragon");
}

/// Every golden has a tolerance for lavapipe and a default one, and every tolerance row
/// belongs to a golden that has a PNG.
#[test]
fn tolerance_table_is_complete() {
    let goldens = ["whitted", "lenses", "bunny", "dragon"];
    for name in goldens {
        for device in [LLVMPIPE, DEFAULT] {
            assert!(
                TOLERANCES
                    .iter()
                    .any(|e| e.golden == name && e.device == device),
                "{name} has no tolerance for {device}"
            );
        }
    }
    for e in TOLERANCES {
        assert!(goldens.contains(&e.golden), "unknown golden {}", e.golden);
        assert!(!e.set_on.is_empty());
        assert!(e.tolerance.max_off < 0.05, "{} is too loose", e.golden);
    }
}
