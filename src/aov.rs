//! Arbitrary output variables: per-pixel pictures of what a render cost and what the camera
//! saw first, from the AOV kernel variants' [`AovPixel`]s. Counts and depth are written as
//! false-colour PNGs with a legend bar (labelled with the range) and as raw floats in OpenEXR;
//! normals and albedo as colour PNGs and EXR.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::gpu::AovPixel;
use crate::output::{write_atomically, write_exr};
use crate::render::Frame;

/// One output variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Aov {
    /// Nodes or cells visited by the pixel's rays and shadow rays: grid cells and tree nodes,
    /// whatever structure each level uses.
    Cells,
    /// Primitives tested by those walks.
    Tests,
    /// Leaf crossings taken by the CSG sweeps of those walks.
    Intervals,
    /// Rays in the pixel's ray tree (camera and secondary).
    Rays,
    /// Shadow rays tested for the pixel.
    ShadowRays,
    /// First-hit shading normal, facing the camera ray.
    Normal,
    /// First-hit distance from the camera.
    Depth,
    /// First-hit diffuse colour.
    Albedo,
}

impl Aov {
    pub const ALL: [Aov; 8] = [
        Aov::Cells,
        Aov::Tests,
        Aov::Intervals,
        Aov::Rays,
        Aov::ShadowRays,
        Aov::Normal,
        Aov::Depth,
        Aov::Albedo,
    ];

    /// The name used on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Cells => "cells",
            Aov::Tests => "tests",
            Aov::Intervals => "intervals",
            Aov::Rays => "rays",
            Aov::ShadowRays => "shadow-rays",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
            Aov::Albedo => "albedo",
        }
    }

    /// What the AOV counts or shows, as the render summary names it.
    pub fn meaning(self) -> &'static str {
        match self {
            Aov::Cells => "nodes or cells visited",
            Aov::Tests => "primitives tested",
            Aov::Intervals => "CSG leaf crossings",
            Aov::Rays => "rays in the ray tree",
            Aov::ShadowRays => "shadow rays",
            Aov::Normal => "first-hit normal",
            Aov::Depth => "first-hit distance",
            Aov::Albedo => "first-hit diffuse colour",
        }
    }

    pub fn parse(name: &str) -> Option<Aov> {
        Aov::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Whether the variable is one number per pixel (drawn in false colour).
    pub fn is_scalar(self) -> bool {
        !matches!(self, Aov::Normal | Aov::Albedo)
    }

    /// The pixel's value: three channels (a scalar repeats its value). Depth is +∞ where the
    /// camera ray missed.
    pub fn value(self, p: &AovPixel) -> [f32; 3] {
        let hit = p.albedo[3] > 0.0;
        let scalar = |v: f32| [v; 3];
        match self {
            Aov::Cells => scalar(p.cells as f32),
            Aov::Tests => scalar(p.tests as f32),
            Aov::Intervals => scalar(p.intervals as f32),
            Aov::Rays => scalar(p.rays as f32),
            Aov::ShadowRays => scalar(p.shadow_rays as f32),
            Aov::Normal => [p.normal_depth[0], p.normal_depth[1], p.normal_depth[2]],
            Aov::Depth => scalar(if hit {
                p.normal_depth[3]
            } else {
                f32::INFINITY
            }),
            Aov::Albedo => [p.albedo[0], p.albedo[1], p.albedo[2]],
        }
    }
}

/// What writing one AOV produced.
#[derive(Clone, Debug, PartialEq)]
pub struct AovOutput {
    pub aov: Aov,
    pub png: PathBuf,
    pub exr: PathBuf,
    /// Smallest and largest finite value (scalars), over all pixels.
    pub range: Option<(f32, f32)>,
}

impl AovOutput {
    /// One line for the render summary.
    pub fn summary(&self) -> String {
        let range = match self.range {
            Some((lo, hi)) => format!(" range {lo}..{hi}"),
            None => String::new(),
        };
        format!(
            "aov {}{range} ({}) | {} | {}",
            self.aov.name(),
            self.aov.meaning(),
            self.png.display(),
            self.exr.display()
        )
    }
}

/// `image.png` → `image.<aov>.<ext>`.
pub fn aov_path(image: &Path, aov: Aov, ext: &str) -> PathBuf {
    let stem = image
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    image.with_file_name(format!("{stem}.{}.{ext}", aov.name()))
}

/// Height in pixels of the legend under a false-colour picture.
const LEGEND_HEIGHT: u32 = 24;

/// Writes `aov` of `frame` beside `image` as `<stem>.<aov>.png` and `<stem>.<aov>.exr`.
pub fn write_aov(frame: &Frame, aov: Aov, image: &Path) -> Result<AovOutput> {
    let pixels = frame.aov.as_deref().ok_or_else(|| Error::InvalidArgument {
        what: "aov",
        msg: "the frame was rendered without AOVs".into(),
    })?;
    let (w, h) = (frame.width, frame.height);
    let values: Vec<[f32; 3]> = pixels.iter().map(|p| aov.value(p)).collect();
    let exr = aov_path(image, aov, "exr");
    let png = aov_path(image, aov, "png");
    write_exr(&exr, w, h, &values)?;
    let (picture, range) = if aov.is_scalar() {
        let finite = values.iter().map(|v| v[0]).filter(|v| v.is_finite());
        let range = finite.fold(None, |r: Option<(f32, f32)>, v| {
            Some(r.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))))
        });
        (false_colour(&values, w, h, range), range)
    } else {
        (colour_picture(aov, &values, w, h), None)
    };
    write_atomically(&png, |temp| {
        picture
            .save_with_format(temp, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
    })?;
    Ok(AovOutput {
        aov,
        png,
        exr,
        range,
    })
}

/// Normals as 0.5 + 0.5·n, albedo sRGB-encoded.
fn colour_picture(aov: Aov, values: &[[f32; 3]], w: u32, h: u32) -> image::RgbImage {
    let encode = |v: [f32; 3]| -> [u8; 3] {
        v.map(|c| {
            let c = match aov {
                Aov::Normal => 0.5 + 0.5 * c,
                _ => srgb(c),
            };
            (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
        })
    };
    image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb(encode(values[(y * w + x) as usize]))
    })
}

fn srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The picture in false colour over `range` (misses and non-finite values black), with a
/// legend bar beneath it: the colour scale from the smallest to the largest value, labelled
/// with both.
fn false_colour(values: &[[f32; 3]], w: u32, h: u32, range: Option<(f32, f32)>) -> image::RgbImage {
    let (lo, hi) = range.unwrap_or((0.0, 0.0));
    let scale = |v: f32| if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
    let mut picture = image::RgbImage::new(w, h + LEGEND_HEIGHT);
    for y in 0..h {
        for x in 0..w {
            let v = values[(y * w + x) as usize][0];
            let c = if v.is_finite() {
                turbo(scale(v))
            } else {
                [0, 0, 0]
            };
            picture.put_pixel(x, y, image::Rgb(c));
        }
    }
    let bar_top = h + 2;
    let bar_bottom = h + 10;
    for x in 0..w {
        let c = turbo(x as f32 / (w.max(2) - 1) as f32);
        for y in bar_top..bar_bottom {
            picture.put_pixel(x, y, image::Rgb(c));
        }
    }
    let white = [255, 255, 255];
    draw_text(&mut picture, &label(lo), 1, bar_bottom + 2, white);
    let text = label(hi);
    let width = text_width(&text);
    draw_text(
        &mut picture,
        &text,
        w.saturating_sub(width + 1),
        bar_bottom + 2,
        white,
    );
    picture
}

fn label(v: f32) -> String {
    if v == v.trunc() && v.abs() < 1e9 {
        format!("{}", v as i64)
    } else {
        format!("{v:.3}")
    }
}

/// Google's Turbo colour map (Mikhailov 2019), by its published polynomial approximation.
fn turbo(t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) as f64;
    let poly = |c: [f64; 6]| c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
    let r = poly([
        0.135_721_38,
        4.615_392_6,
        -42.660_322_6,
        132.131_082_9,
        -152.942_393_9,
        59.286_379_5,
    ]);
    let g = poly([
        0.091_402_61,
        2.194_188_39,
        4.842_966_58,
        -14.185_033_8,
        4.277_298_55,
        2.829_566_04,
    ]);
    let b = poly([
        0.106_673_3,
        12.641_946_08,
        -60.582_048_36,
        110.362_767_1,
        -89.903_109_5,
        27.348_249_5,
    ]);
    [r, g, b].map(|c| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
}

/// A 3×5 pixel font for the legend's numbers, drawn at twice that size.
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        'e' => [0b000, 0b111, 0b111, 0b100, 0b111],
        '+' => [0b000, 0b010, 0b111, 0b010, 0b000],
        _ => return None,
    })
}

const GLYPH_SCALE: u32 = 2;

fn text_width(text: &str) -> u32 {
    text.chars().count() as u32 * 4 * GLYPH_SCALE
}

fn draw_text(picture: &mut image::RgbImage, text: &str, x0: u32, y0: u32, colour: [u8; 3]) {
    for (i, c) in text.chars().enumerate() {
        let Some(rows) = glyph(c) else { continue };
        for (row, bits) in rows.iter().enumerate() {
            for col in 0..3u32 {
                if bits & (0b100 >> col) == 0 {
                    continue;
                }
                for dy in 0..GLYPH_SCALE {
                    for dx in 0..GLYPH_SCALE {
                        let x = x0 + (i as u32 * 4 + col) * GLYPH_SCALE + dx;
                        let y = y0 + row as u32 * GLYPH_SCALE + dy;
                        if x < picture.width() && y < picture.height() {
                            picture.put_pixel(x, y, image::Rgb(colour));
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for aov in Aov::ALL {
            assert_eq!(Aov::parse(aov.name()), Some(aov));
        }
        assert_eq!(Aov::parse("nope"), None);
    }

    #[test]
    fn paths_sit_beside_the_image() {
        assert_eq!(
            aov_path(Path::new("out/a.png"), Aov::ShadowRays, "exr"),
            PathBuf::from("out/a.shadow-rays.exr")
        );
    }

    #[test]
    fn turbo_runs_blue_green_red() {
        let dominant = |t: f32| {
            let c = turbo(t);
            (0..3).max_by_key(|&i| c[i]).unwrap_or(0)
        };
        assert_eq!(dominant(0.15), 2, "{:?}", turbo(0.15));
        assert_eq!(dominant(0.5), 1, "{:?}", turbo(0.5));
        assert_eq!(dominant(0.9), 0, "{:?}", turbo(0.9));
        // Both ends are dark.
        assert!(turbo(0.0).iter().all(|&c| c < 64) && turbo(1.0)[1] < 32);
    }

    #[test]
    fn each_count_reads_its_own_field() {
        let p = AovPixel {
            cells: 1,
            tests: 2,
            intervals: 3,
            rays: 4,
            shadow_rays: 5,
            ..Default::default()
        };
        let counts = [
            (Aov::Cells, 1.0),
            (Aov::Tests, 2.0),
            (Aov::Intervals, 3.0),
            (Aov::Rays, 4.0),
            (Aov::ShadowRays, 5.0),
        ];
        for (aov, want) in counts {
            assert!(aov.is_scalar());
            assert_eq!(aov.value(&p), [want; 3], "{}", aov.name());
        }
    }

    #[test]
    fn depth_of_a_miss_is_infinite() {
        let miss = AovPixel::default();
        assert_eq!(Aov::Depth.value(&miss), [f32::INFINITY; 3]);
        let hit = AovPixel {
            normal_depth: [0.0, 1.0, 0.0, 2.5],
            albedo: [0.5, 0.5, 0.5, 1.0],
            ..Default::default()
        };
        assert_eq!(Aov::Depth.value(&hit), [2.5; 3]);
    }

    #[test]
    fn legend_labels_every_digit() {
        for c in "0123456789.-e+".chars() {
            assert!(glyph(c).is_some(), "{c}");
        }
        assert_eq!(label(153.0), "153");
        assert_eq!(label(2.5), "2.500");
    }
}
