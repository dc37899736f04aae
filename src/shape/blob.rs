//! The blob (`type = "blob"`): the iso-surface `F(p) = threshold` of POV-Ray 3.7's field
//! `F(p) = Σ strength·(1 − (d/radius)²)²` over the components whose distance d from p is below
//! their radius (0 beyond), inside where `F > threshold`. GPU twin: glsl/common/shapes/blob.glsl.
//!
//! Along a line each component's influence is the interval where the line is within its radius,
//! and on each piece between consecutive interval ends the field is one quartic in t: the
//! crossings are that piecewise quartic's sign changes, found exactly piece by piece
//! ([`super::poly::roots_in`]).
//!
//! Packed (by the geometry builder, as it takes more than one record): the blob's record holds
//! a = (threshold, first component record, component count, 0) and each component's record
//! a = (center, radius), b = (strength, 1/radius², 0, 0).

use glam::{DVec3, Vec3};

use super::{poly, sphere, Crossing};

/// One field source of a blob.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlobComponent {
    pub center: Vec3,
    pub radius: f32,
    /// Negative strengths subtract.
    pub strength: f32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Blob {
    /// > 0; the surface is where the field equals it.
    pub threshold: f32,
    /// At least one, and at least one with a positive strength.
    pub components: Vec<BlobComponent>,
}

impl Blob {
    /// The union of the positive components' spheres: the field is at most the positive
    /// components' sum, which is 0 outside them.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for c in self.components.iter().filter(|c| c.strength > 0.0) {
            lo = lo.min(c.center - Vec3::splat(c.radius));
            hi = hi.max(c.center + Vec3::splat(c.radius));
        }
        (lo, hi)
    }

    /// F(p).
    pub fn field(&self, p: DVec3) -> f64 {
        self.components
            .iter()
            .map(|c| {
                let r2 = (c.radius as f64).powi(2);
                let q = 1.0 - (p - c.center.as_dvec3()).length_squared() / r2;
                if q > 0.0 {
                    c.strength as f64 * q * q
                } else {
                    0.0
                }
            })
            .sum()
    }

    /// `threshold − F(p)`: negative inside, like every kind's implicit function.
    pub fn implicit(&self, p: DVec3) -> f64 {
        self.threshold as f64 - self.field(p)
    }

    /// Every crossing of the line with the surface, in increasing t: the sign changes of
    /// `F(o + t·d) − threshold`.
    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        // Each component's interval of influence.
        let spans: Vec<(&BlobComponent, f64, f64)> = self
            .components
            .iter()
            .filter_map(|c| {
                let r = sphere::roots(o, d, c.center.as_dvec3(), c.radius as f64);
                (r.len() == 2).then(|| (c, r[0], r[1]))
            })
            .collect();
        let mut ends: Vec<f64> = spans.iter().flat_map(|&(_, a, b)| [a, b]).collect();
        ends.sort_by(f64::total_cmp);
        ends.dedup();
        let threshold = self.threshold as f64;
        let mut candidates: Vec<f64> = Vec::new();
        for piece in ends.windows(2) {
            let (a, b) = (piece[0], piece[1]);
            let mid = 0.5 * (a + b);
            // F − threshold as a quartic in x = t − a.
            let mut k = [-threshold, 0.0, 0.0, 0.0, 0.0];
            let mut active = false;
            for &(c, t0, t1) in &spans {
                if !(t0 < mid && mid < t1) {
                    continue;
                }
                active = true;
                let r2 = (c.radius as f64).powi(2);
                let oc = o + a * d - c.center.as_dvec3();
                // q(x) = 1 − |oc + x·d|²/r² = q0 + q1 x + q2 x²
                let q0 = 1.0 - oc.length_squared() / r2;
                let q1 = -2.0 * oc.dot(d) / r2;
                let q2 = -d.length_squared() / r2;
                let s = c.strength as f64;
                k[0] += s * q0 * q0;
                k[1] += s * 2.0 * q0 * q1;
                k[2] += s * (q1 * q1 + 2.0 * q0 * q2);
                k[3] += s * 2.0 * q1 * q2;
                k[4] += s * q2 * q2;
            }
            if active {
                candidates.extend(poly::roots_in(&k, 0.0, b - a).into_iter().map(|x| a + x));
            }
        }
        candidates.sort_by(f64::total_cmp);
        candidates.dedup();
        // Keep the sign changes only, so that crossings alternate between entering and leaving
        // (a root where the field only touches the threshold is no crossing).
        let mut crossings = Vec::new();
        let mut inside = false;
        for (i, &t) in candidates.iter().enumerate() {
            let next = candidates.get(i + 1).copied();
            let probe = match next {
                Some(n) => 0.5 * (t + n),
                None => t + 1.0 + t.abs() * 1e-3,
            };
            let after = self.field(o + probe * d) > threshold;
            if after != inside {
                crossings.push(Crossing { t, part: 0 });
                inside = after;
            }
        }
        crossings
    }

    /// The outward normal, −∇F (unnormalised).
    pub fn normal(&self, p: DVec3) -> DVec3 {
        self.components
            .iter()
            .map(|c| {
                let r2 = (c.radius as f64).powi(2);
                let v = p - c.center.as_dvec3();
                let q = 1.0 - v.length_squared() / r2;
                if q > 0.0 {
                    v * (4.0 * c.strength as f64 * q / r2)
                } else {
                    DVec3::ZERO
                }
            })
            .sum()
    }
}
