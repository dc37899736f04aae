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
pub const MAX_AA_DEPTH: u32 = 3;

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
}
