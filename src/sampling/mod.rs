//! Where a pixel's samples lie, how they are weighted, and the counter-based random numbers
//! behind both: the CPU twin of glsl/common/random.glsl and glsl/common/sampling.glsl.

use crate::gpu;

pub mod light;
pub mod lobe;

/// Where a pixel's samples lie.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Sampler {
    /// At the centres of an N×N grid of strata (POV-Ray's `+AM1` positions).
    #[default]
    Grid,
    /// One uniform sample in each of the N×N strata.
    Jittered,
    /// N×N samples uniform over the pixel.
    Random,
    /// The pixel's corners and centre, subdivided where they differ (POV-Ray's `+AM2`).
    Adaptive,
}

/// The filter samples are weighted by, by their offset from a pixel's centre.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Filter {
    #[default]
    Box,
    Tent,
    Gaussian,
    Mitchell,
}

impl Sampler {
    pub const ALL: [Sampler; 4] = [
        Sampler::Grid,
        Sampler::Jittered,
        Sampler::Adaptive,
        Sampler::Random,
    ];

    /// The scene-file and command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Sampler::Grid => "grid",
            Sampler::Jittered => "jittered",
            Sampler::Random => "random",
            Sampler::Adaptive => "adaptive",
        }
    }

    pub fn code(self) -> u32 {
        match self {
            Sampler::Grid => gpu::SAMPLER_GRID,
            Sampler::Jittered => gpu::SAMPLER_JITTERED,
            Sampler::Random => gpu::SAMPLER_RANDOM,
            Sampler::Adaptive => gpu::SAMPLER_ADAPTIVE,
        }
    }
}

impl Filter {
    pub const ALL: [Filter; 4] = [
        Filter::Box,
        Filter::Tent,
        Filter::Gaussian,
        Filter::Mitchell,
    ];

    /// The scene-file and command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Filter::Box => "box",
            Filter::Tent => "tent",
            Filter::Gaussian => "gaussian",
            Filter::Mitchell => "mitchell",
        }
    }

    pub fn code(self) -> u32 {
        match self {
            Filter::Box => gpu::FILTER_BOX,
            Filter::Tent => gpu::FILTER_TENT,
            Filter::Gaussian => gpu::FILTER_GAUSSIAN,
            Filter::Mitchell => gpu::FILTER_MITCHELL,
        }
    }

    /// The radius, in pixels, a filter has unless one is given: the box stays within its pixel.
    pub fn default_radius(self) -> f32 {
        match self {
            Filter::Box => 0.5,
            Filter::Tent => 1.0,
            Filter::Gaussian => 1.5,
            Filter::Mitchell => 2.0,
        }
    }
}

/// Largest N of N×N samples per pixel.
pub const MAX_SAMPLES: u32 = 64;
/// Largest filter radius, in pixels.
pub const MAX_FILTER_RADIUS: f32 = 8.0;
/// Deepest adaptive subdivision: 2^depth × 2^depth squares per pixel.
pub const MAX_AA_DEPTH: u32 = gpu::MAX_AA_DEPTH;

/// How a pixel is sampled and reconstructed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampling {
    /// N: N×N samples per pixel (the non-adaptive samplers).
    pub samples: u32,
    pub sampler: Sampler,
    pub filter: Filter,
    /// In pixels; `None` for the filter's [`Filter::default_radius`].
    pub filter_radius: Option<f32>,
    pub seed: u32,
    /// Adaptive: a square is subdivided where its samples differ by more than this (any
    /// channel, linear RGB).
    pub aa_threshold: f32,
    /// Adaptive: the deepest subdivision.
    pub aa_depth: u32,
}

impl Default for Sampling {
    fn default() -> Self {
        Sampling {
            samples: 1,
            sampler: Sampler::Grid,
            filter: Filter::Box,
            filter_radius: None,
            seed: 0,
            aa_threshold: 0.1,
            aa_depth: MAX_AA_DEPTH,
        }
    }
}

impl Sampling {
    pub fn radius(&self) -> f32 {
        self.filter_radius
            .unwrap_or_else(|| self.filter.default_radius())
    }

    /// Why these settings cannot be rendered, if they cannot.
    pub fn error(&self) -> Option<String> {
        if !(1..=MAX_SAMPLES).contains(&self.samples) {
            return Some(format!(
                "samples {}: must be 1 to {MAX_SAMPLES} (N of N×N per pixel)",
                self.samples
            ));
        }
        let r = self.radius();
        if !(r.is_finite() && r > 0.0 && r <= MAX_FILTER_RADIUS) {
            return Some(format!(
                "filter_radius {r}: must be in (0, {MAX_FILTER_RADIUS}] pixels"
            ));
        }
        if !(self.aa_threshold.is_finite() && self.aa_threshold >= 0.0) {
            return Some(format!(
                "aa_threshold {}: must be a number >= 0",
                self.aa_threshold
            ));
        }
        if !(1..=MAX_AA_DEPTH).contains(&self.aa_depth) {
            return Some(format!(
                "aa_depth {}: must be 1 to {MAX_AA_DEPTH}",
                self.aa_depth
            ));
        }
        None
    }
}

/// pcg4d (Jarzynski & Olano 2020, "Hash Functions for GPU Rendering").
pub fn pcg4d(v: [u32; 4]) -> [u32; 4] {
    let [mut x, mut y, mut z, mut w] =
        v.map(|c| c.wrapping_mul(1_664_525).wrapping_add(1_013_904_223));
    x = x.wrapping_add(y.wrapping_mul(w));
    y = y.wrapping_add(z.wrapping_mul(x));
    z = z.wrapping_add(x.wrapping_mul(y));
    w = w.wrapping_add(y.wrapping_mul(z));
    [x, y, z, w] = [x ^ (x >> 16), y ^ (y >> 16), z ^ (z >> 16), w ^ (w >> 16)];
    x = x.wrapping_add(y.wrapping_mul(w));
    y = y.wrapping_add(z.wrapping_mul(x));
    z = z.wrapping_add(x.wrapping_mul(y));
    w = w.wrapping_add(y.wrapping_mul(z));
    [x, y, z, w]
}

/// Four numbers uniform in [0, 1) for sample `sample` of the sample keyed `key` (an image
/// pixel's coordinates), as the kernels draw them.
pub fn random4(key: [u32; 2], sample: u32, bounce: u32, dim: u32, seed: u32) -> [f32; 4] {
    let mut v = pcg4d([key[0], key[1], sample, seed]);
    v[0] ^= (bounce << 16) | dim;
    pcg4d(v).map(|c| (c >> 8) as f32 * (1.0 / 16_777_216.0))
}

/// Offset from the pixel's centre, in pixels within [-1/2, 1/2)², of sample `s` of the N×N
/// samples of pixel `pixel` (image coordinates; margin pixels may be negative): the CPU twin of
/// `sample_offset` in glsl/common/sampling.glsl, which draws every sampler but grid and random
/// as one uniform point per stratum.
pub fn sample_offset(sampling: &Sampling, pixel: [i32; 2], s: u32) -> [f32; 2] {
    let n = sampling.samples;
    let stratum = [(s % n) as f32, (s / n) as f32];
    let u = match sampling.sampler {
        Sampler::Grid => [0.5, 0.5],
        Sampler::Jittered | Sampler::Random | Sampler::Adaptive => {
            let r = random4(
                [pixel[0] as u32, pixel[1] as u32],
                s,
                0,
                gpu::DIM_PIXEL,
                sampling.seed,
            );
            [r[0], r[1]]
        }
    };
    if sampling.sampler == Sampler::Random {
        return [u[0] - 0.5, u[1] - 0.5];
    }
    [
        (stratum[0] + u[0]) / n as f32 - 0.5,
        (stratum[1] + u[1]) / n as f32 - 0.5,
    ]
}

/// One axis of filter `filter` of radius `r` at offset `x` (pixels): the CPU twin of
/// `filter_1d` in glsl/common/sampling.glsl.
pub fn filter_1d(filter: Filter, x: f32, r: f32) -> f32 {
    let x = x.abs();
    if x > r {
        return 0.0;
    }
    match filter {
        Filter::Box => 1.0,
        Filter::Tent => 1.0 - x / r,
        Filter::Gaussian => {
            let s = r / 3.0;
            let k = -0.5 / (s * s);
            ((k * x * x).exp() - (k * r * r).exp()).max(0.0)
        }
        Filter::Mitchell => {
            let t = 2.0 * x / r;
            const B: f32 = 1.0 / 3.0;
            const C: f32 = 1.0 / 3.0;
            let (t2, t3) = (t * t, t * t * t);
            if t < 1.0 {
                ((12.0 - 9.0 * B - 6.0 * C) * t3
                    + (-18.0 + 12.0 * B + 6.0 * C) * t2
                    + (6.0 - 2.0 * B))
                    / 6.0
            } else {
                ((-B - 6.0 * C) * t3
                    + (6.0 * B + 30.0 * C) * t2
                    + (-12.0 * B - 48.0 * C) * t
                    + (8.0 * B + 24.0 * C))
                    / 6.0
            }
        }
    }
}

/// The weight of a sample at offset `d` (pixels) from a pixel's centre: the separable filter
/// of glsl/common/sampling.glsl's `filter_weight`.
pub fn filter_weight(sampling: &Sampling, d: [f32; 2]) -> f32 {
    let r = sampling.radius();
    filter_1d(sampling.filter, d[0], r) * filter_1d(sampling.filter, d[1], r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_numbers_are_uniform_and_keyed_by_every_input() {
        let base = random4([3, 4], 0, 0, 0, 0);
        for other in [
            random4([4, 3], 0, 0, 0, 0),
            random4([3, 4], 1, 0, 0, 0),
            random4([3, 4], 0, 1, 0, 0),
            random4([3, 4], 0, 0, 1, 0),
            random4([3, 4], 0, 0, 0, 1),
        ] {
            assert_ne!(base, other);
        }
        // Mean and variance of 40 000 draws against U[0, 1): 1/2 and 1/12.
        let n = 10_000;
        let draws: Vec<f32> = (0..n)
            .flat_map(|i| random4([i % 100, i / 100], 7, 2, 5, 11))
            .collect();
        let mean = draws.iter().sum::<f32>() / draws.len() as f32;
        let var = draws.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / draws.len() as f32;
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "variance {var}");
        assert!(draws.iter().all(|&x| (0.0..1.0).contains(&x)));
    }

    #[test]
    fn grid_samples_lie_at_strata_centres() {
        let sampling = Sampling {
            samples: 3,
            ..Sampling::default()
        };
        let third = 1.0 / 3.0;
        for s in 0..9 {
            let [x, y] = sample_offset(&sampling, [5, -2], s);
            let expect = [
                [-third, 0.0, third][(s % 3) as usize],
                [-third, 0.0, third][(s / 3) as usize],
            ];
            assert!(
                (x - expect[0]).abs() < 1e-6 && (y - expect[1]).abs() < 1e-6,
                "sample {s}: ({x}, {y}), expected {expect:?}"
            );
        }
    }

    #[test]
    fn jittered_samples_lie_in_their_strata_and_random_ones_in_the_pixel() {
        for n in [1, 2, 3, 5] {
            let jittered = Sampling {
                samples: n,
                sampler: Sampler::Jittered,
                seed: 9,
                ..Sampling::default()
            };
            let random = Sampling {
                sampler: Sampler::Random,
                ..jittered
            };
            for pixel in [[0, 0], [7, 3], [-2, 40]] {
                for s in 0..n * n {
                    let [x, y] = sample_offset(&jittered, pixel, s);
                    let (i, j) = ((s % n) as f32, (s / n) as f32);
                    let cell = |v: f32, k: f32| {
                        let lo = k / n as f32 - 0.5;
                        v >= lo - 1e-6 && v < lo + 1.0 / n as f32 + 1e-6
                    };
                    assert!(cell(x, i) && cell(y, j), "{n}x{n} sample {s}: ({x}, {y})");
                    let [x, y] = sample_offset(&random, pixel, s);
                    assert!((-0.5..0.5).contains(&x) && (-0.5..0.5).contains(&y));
                }
            }
        }
    }

    #[test]
    fn filters_fall_to_zero_at_their_radius_and_peak_at_the_centre() {
        for filter in Filter::ALL {
            for r in [0.5, 1.0, 1.5, 2.0, 3.7] {
                let peak = filter_1d(filter, 0.0, r);
                assert!(peak > 0.0);
                assert_eq!(filter_1d(filter, r * 1.0001, r), 0.0, "{filter:?} r {r}");
                if filter != Filter::Box {
                    assert!(filter_1d(filter, r, r).abs() < 1e-6, "{filter:?} r {r}");
                }
                for k in 1..100 {
                    let x = r * k as f32 / 100.0;
                    assert!(filter_1d(filter, x, r) <= peak, "{filter:?} r {r} x {x}");
                    assert_eq!(filter_1d(filter, x, r), filter_1d(filter, -x, r));
                }
            }
        }
        // Mitchell–Netravali (B = C = 1/3) at its knots on the unit radius 2: 8/9 at 0, 1/18
        // at 1 (t = 1), 0 at 2.
        assert!((filter_1d(Filter::Mitchell, 0.0, 2.0) - 8.0 / 9.0).abs() < 1e-6);
        assert!((filter_1d(Filter::Mitchell, 1.0, 2.0) - 1.0 / 18.0).abs() < 1e-6);
    }
}
