//! The Phong lobe that spreads rough reflection and transmission (Phong 1975; sampled as in
//! Lafortune & Willems 1994): the CPU twin of glsl/common/lobes.glsl.
//!
//! A rough surface sends its one secondary ray in a direction ω drawn around the perfect one
//! (the mirror or refracted direction) with density `p(ω) = (n + 1)/(2π)·cosⁿα`, α the angle
//! between ω and the perfect direction. The exponent comes from the roughness r in (0, 1] as
//! `n = 2/r² − 2` (the Phong exponent matching a Beckmann roughness r, Walter et al. 2007), so
//! r = 1 is a uniform hemisphere around the perfect direction and r → 0 a mirror. Since ω is
//! drawn with exactly that density, the ray's weight stays kr (or kt·Ot).

use glam::Vec3;

/// The Phong exponent of roughness `r` in (0, 1].
pub fn phong_exponent(r: f32) -> f32 {
    2.0 / (r * r) - 2.0
}

/// Two unit vectors completing unit `n` to a right-handed orthonormal basis (Duff et al. 2017,
/// "Building an Orthonormal Basis, Revisited").
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let s = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + s * n.x * n.x * a, s * b, -s * n.x),
        Vec3::new(b, s + n.y * n.y * a, -n.y),
    )
}

/// A direction of the Phong lobe of exponent `n` around unit `axis`, from two uniform numbers:
/// `cos α = u₀^(1/(n+1))`, azimuth `2π·u₁`.
pub fn sample_phong_lobe(axis: Vec3, n: f32, u: [f32; 2]) -> Vec3 {
    let cos_a = u[0].powf(1.0 / (n + 1.0));
    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * u[1];
    let (t1, t2) = orthonormal_basis(axis);
    (sin_a * phi.cos()) * t1 + (sin_a * phi.sin()) * t2 + cos_a * axis
}

/// `dir` mirrored into the half-space `side` points into, when it is not already there: a lobe
/// direction that would cross the surface is folded back, keeping the lobe's whole weight.
pub fn fold_to_side(dir: Vec3, side: Vec3) -> Vec3 {
    let d = dir.dot(side);
    if d < 0.0 {
        dir - 2.0 * d * side
    } else {
        dir
    }
}

/// A rough secondary ray: around `perfect`, folded to the side `side` points to.
pub fn rough_direction(perfect: Vec3, roughness: f32, side: Vec3, u: [f32; 2]) -> Vec3 {
    let dir = sample_phong_lobe(perfect, phong_exponent(roughness), u);
    fold_to_side(dir, side).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::random4;

    fn draws(n: u32) -> impl Iterator<Item = [f32; 2]> {
        (0..n).map(|i| {
            let r = random4([i % 512, i / 512], 0, 1, crate::gpu::DIM_REFLECTION, 3);
            [r[0], r[1]]
        })
    }

    #[test]
    fn basis_is_orthonormal() {
        for n in [
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            -Vec3::Z,
            Vec3::new(0.3, -0.8, -0.2).normalize(),
        ] {
            let (a, b) = orthonormal_basis(n);
            for (x, y) in [(a, b), (a, n), (b, n)] {
                assert!(x.dot(y).abs() < 1e-6);
            }
            assert!((a.length() - 1.0).abs() < 1e-6 && (b.length() - 1.0).abs() < 1e-6);
            assert!((a.cross(b) - n).length() < 1e-5, "right-handed for {n}");
        }
    }

    #[test]
    fn exponent_of_roughness() {
        assert_eq!(phong_exponent(1.0), 0.0);
        assert_eq!(phong_exponent(0.5), 6.0);
        assert!(phong_exponent(0.01) > 19_000.0);
    }

    /// The moments of cos α under p(ω) ∝ cosⁿα: E[cos α] = (n+1)/(n+2),
    /// E[cos²α] = (n+1)/(n+3); the azimuth is uniform, so the mean direction lies on the axis.
    #[test]
    fn lobe_moments_match_the_phong_density() {
        let axis = Vec3::new(0.2, 0.9, -0.4).normalize();
        let count = 200_000;
        for r in [0.1, 0.3, 0.6, 1.0] {
            let n = phong_exponent(r);
            let (mut c1, mut c2, mut mean) = (0.0f64, 0.0f64, Vec3::ZERO.as_dvec3());
            for u in draws(count) {
                let w = sample_phong_lobe(axis, n, u);
                assert!((w.length() - 1.0).abs() < 1e-5);
                let c = f64::from(w.dot(axis));
                c1 += c;
                c2 += c * c;
                mean += w.as_dvec3();
            }
            let k = f64::from(count);
            let n = f64::from(n);
            let (e1, e2) = ((n + 1.0) / (n + 2.0), (n + 1.0) / (n + 3.0));
            // Standard errors are below 0.001 for every r here; 0.003 is three of them.
            assert!(
                (c1 / k - e1).abs() < 0.003,
                "r {r}: E[cos] {} vs {e1}",
                c1 / k
            );
            assert!(
                (c2 / k - e2).abs() < 0.003,
                "r {r}: E[cos²] {} vs {e2}",
                c2 / k
            );
            let off_axis = (mean / k - axis.as_dvec3() * (c1 / k)).length();
            assert!(
                off_axis < 0.005,
                "r {r}: mean direction off the axis by {off_axis}"
            );
        }
    }

    #[test]
    fn folded_directions_stay_on_their_side() {
        let side = Vec3::Y;
        // A lobe around a grazing direction: about half its draws cross the surface.
        let axis = Vec3::new(1.0, 0.05, 0.0).normalize();
        let mut folded = 0;
        for u in draws(10_000) {
            let w = sample_phong_lobe(axis, 0.0, u);
            let f = rough_direction(axis, 1.0, side, u);
            assert!(f.dot(side) >= 0.0);
            if w.dot(side) < 0.0 {
                folded += 1;
                assert!((f - Vec3::new(w.x, -w.y, w.z)).length() < 1e-5);
            }
        }
        assert!((4000..5000).contains(&folded), "{folded} folded");
    }
}
