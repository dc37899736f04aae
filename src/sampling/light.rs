//! Points of area lights: the CPU twin of glsl/common/lights.glsl.
//!
//! Light `l`'s shadow sample `k` at a shading point takes two uniform numbers from dimension
//! `DIM_LIGHT + l·MAX_LIGHT_SAMPLES + k`. Of a light's `samples`, the first `sx·sy` are jittered
//! over an sx × sy grid of the unit square (sx = ⌊√samples⌋, sy = ⌊samples/sx⌋) and the rest
//! are uniform over it; the square is then mapped onto the light's shape by an area-preserving
//! map (so the strata stay equal in area), or for a sphere onto the cap the point sees.

use glam::Vec3;

use crate::gpu::{self, GpuLight};

/// The sx × sy grid a light's samples are jittered over.
pub fn strata(samples: u32) -> (u32, u32) {
    let sx = (samples.max(1) as f64).sqrt().floor() as u32;
    (sx, samples.max(1) / sx)
}

/// Sample `k`'s point of the unit square from its uniform numbers `u`.
pub fn stratified(k: u32, strata: (u32, u32), u: [f32; 2]) -> [f32; 2] {
    let (sx, sy) = strata;
    if k >= sx * sy {
        return u;
    }
    [
        ((k % sx) as f32 + u[0]) / sx as f32,
        ((k / sx) as f32 + u[1]) / sy as f32,
    ]
}

/// A point of the unit disk from a point of the unit square, area-preserving (Shirley & Chiu
/// 1997); the twin of `concentric_disk` in glsl/common/sampling.glsl.
pub fn concentric_disk(u: [f32; 2]) -> [f32; 2] {
    let (x, y) = (2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
    if x == 0.0 && y == 0.0 {
        return [0.0, 0.0];
    }
    let (r, phi) = if x.abs() > y.abs() {
        (x, std::f32::consts::FRAC_PI_4 * (y / x))
    } else {
        (
            y,
            std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (x / y),
        )
    };
    [r * phi.cos(), r * phi.sin()]
}

/// The point of the sphere (`center`, `radius`) that `p` sees in the direction drawn uniformly
/// in solid angle over the cone the sphere subtends (Shirley et al. 1996; pbrt's
/// `Sphere::Sample`). A point inside the sphere gets a uniform point of the whole surface.
pub fn sphere_cap_point(center: Vec3, radius: f32, p: Vec3, u: [f32; 2]) -> Vec3 {
    let wc = center - p;
    let dc2 = wc.dot(wc);
    let r2 = radius * radius;
    let phi = std::f32::consts::TAU * u[1];
    if dc2 <= r2 {
        let z = 1.0 - 2.0 * u[0];
        let s = (1.0 - z * z).max(0.0).sqrt();
        return center + radius * Vec3::new(s * phi.cos(), s * phi.sin(), z);
    }
    let dc = dc2.sqrt();
    let sin2_max = r2 / dc2;
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    // 1 − cos θ, kept accurate for small cones: 1 − cos θmax = sin²θmax / (1 + cos θmax).
    let x = u[0] * (sin2_max / (1.0 + cos_max));
    let cos_t = 1.0 - x;
    let sin2_t = (x * (2.0 - x)).max(0.0);
    let sin_t = sin2_t.sqrt();
    // Distance along the direction to the near side of the sphere.
    let ds = dc * cos_t - (r2 - dc2 * sin2_t).max(0.0).sqrt();
    let w = wc / dc;
    let (t1, t2) = super::lobe::orthonormal_basis(w);
    let dir = (sin_t * phi.cos()) * t1 + (sin_t * phi.sin()) * t2 + cos_t * w;
    p + ds * dir
}

/// Where shadow sample `k` of `light` goes from shading point `p`, given its uniform numbers.
pub fn sample_point(light: &GpuLight, k: u32, p: Vec3, u: [f32; 2]) -> Vec3 {
    let center = Vec3::from_slice(&light.position[..3]);
    let axis_u = Vec3::from_slice(&light.axis_u[..3]);
    let axis_v = Vec3::from_slice(&light.axis_v[..3]);
    let s = stratified(k, (light.strata_x, light.strata_y), u);
    match light.shape {
        gpu::LIGHT_RECTANGLE => center + (s[0] - 0.5) * axis_u + (s[1] - 0.5) * axis_v,
        gpu::LIGHT_DISK => {
            let d = concentric_disk(s);
            center + d[0] * axis_u + d[1] * axis_v
        }
        gpu::LIGHT_SPHERE => sphere_cap_point(center, light.axis_u[3], p, s),
        _ => center,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strata_cover_the_samples() {
        assert_eq!(strata(1), (1, 1));
        assert_eq!(strata(16), (4, 4));
        assert_eq!(strata(8), (2, 4));
        assert_eq!(strata(17), (4, 4));
        assert_eq!(strata(256), (16, 16));
        for n in 1..=gpu::MAX_LIGHT_SAMPLES {
            let (sx, sy) = strata(n);
            assert!(sx * sy <= n && n - sx * sy < sx + sy + 1, "{n}: {sx}×{sy}");
        }
    }

    #[test]
    fn disk_points_are_uniform_and_inside() {
        let (mut r2, count) = (0.0f64, 100_000);
        for i in 0..count {
            let u = crate::sampling::random4([i, 0], 0, 0, gpu::DIM_LIGHT, 1);
            let [x, y] = concentric_disk([u[0], u[1]]);
            let d2 = f64::from(x * x + y * y);
            assert!(d2 <= 1.0 + 1e-6);
            r2 += d2;
        }
        // Uniform over the unit disk: E[r²] = 1/2.
        assert!((r2 / f64::from(count) - 0.5).abs() < 0.003);
    }

    #[test]
    fn sphere_points_lie_on_the_cap_the_point_sees() {
        let (center, radius, p) = (Vec3::new(0.0, 5.0, 0.0), 1.0, Vec3::ZERO);
        // The cap p sees ends where the tangent from p touches: y ≤ 5 − r²/d = 4.8.
        for i in 0..1000 {
            let u = crate::sampling::random4([i, 7], 0, 0, gpu::DIM_LIGHT, 1);
            let q = sphere_cap_point(center, radius, p, [u[0], u[1]]);
            assert!(((q - center).length() - radius).abs() < 1e-5);
            assert!(q.y <= 4.8 + 1e-4, "{q}");
        }
        // A tiny, far sphere: the points stay on it without cancelling to nothing.
        let q = sphere_cap_point(Vec3::new(0.0, 1000.0, 0.0), 1e-3, p, [0.7, 0.3]);
        assert!(((q - Vec3::new(0.0, 1000.0, 0.0)).length() - 1e-3).abs() < 1e-4);
    }
}
