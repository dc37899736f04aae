//! The quadric A x² + B y² + C z² + D xy + E xz + F yz + G x + H y + I z + J = 0, inside where
//! it is negative, clipped (cut open, not capped) to the object-space box [min, max]. GPU twin:
//! glsl/common/shapes/quadric.glsl.
//!
//! Packed: a = (A, B, C, D), b = (E, F, G, H), c = (I, J, min.x, min.y),
//! d = (min.z, max.x, max.y, max.z); in world space when the transform is the identity.

use glam::{Affine3A, DVec3, Vec3};

use super::{non_identity, quadratic_roots, Crossing, Kind, Packed};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadric {
    /// A..J.
    pub coefficients: [f32; 10],
    pub min: Vec3,
    pub max: Vec3,
}

impl Quadric {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.min, self.max)
    }

    fn k(&self) -> [f64; 10] {
        self.coefficients.map(|c| c as f64)
    }

    pub fn implicit(&self, p: DVec3) -> f64 {
        let [a, b, c, d, e, f, g, h, i, j] = self.k();
        let (x, y, z) = (p.x, p.y, p.z);
        a * x * x
            + b * y * y
            + c * z * z
            + d * x * y
            + e * x * z
            + f * y * z
            + g * x
            + h * y
            + i * z
            + j
    }

    /// The quadric along the line: f(o + t·d) = qa t² + qb t + qc, as (qa, qb, qc).
    pub fn along(&self, o: DVec3, d: DVec3) -> (f64, f64, f64) {
        let [a, b, c, dd, e, f, g, h, i, _] = self.k();
        let qa = a * d.x * d.x
            + b * d.y * d.y
            + c * d.z * d.z
            + dd * d.x * d.y
            + e * d.x * d.z
            + f * d.y * d.z;
        let qb = 2.0 * (a * o.x * d.x + b * o.y * d.y + c * o.z * d.z)
            + dd * (o.x * d.y + o.y * d.x)
            + e * (o.x * d.z + o.z * d.x)
            + f * (o.y * d.z + o.z * d.y)
            + g * d.x
            + h * d.y
            + i * d.z;
        (qa, qb, self.implicit(o))
    }

    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        let (qa, qb, qc) = self.along(o, d);
        let (lo, hi) = (self.min.as_dvec3(), self.max.as_dvec3());
        quadratic_roots(qa, qb, qc)
            .into_iter()
            .filter(|&t| {
                let p = o + t * d;
                p.cmpge(lo).all() && p.cmple(hi).all()
            })
            .map(|t| Crossing { t, part: 0 })
            .collect()
    }

    pub fn normal(&self, p: DVec3) -> DVec3 {
        let [a, b, c, d, e, f, g, h, i, _] = self.k();
        DVec3::new(
            2.0 * a * p.x + d * p.y + e * p.z + g,
            2.0 * b * p.y + d * p.x + f * p.z + h,
            2.0 * c * p.z + e * p.x + f * p.y + i,
        )
    }

    pub fn pack(&self, transform: Affine3A) -> Packed {
        let [a, b, c, d, e, f, g, h, i, j] = self.coefficients;
        let (lo, hi) = (self.min, self.max);
        Packed::new(
            Kind::Quadric,
            [
                [a, b, c, d],
                [e, f, g, h],
                [i, j, lo.x, lo.y],
                [lo.z, hi.x, hi.y, hi.z],
            ],
            non_identity(transform),
        )
    }
}
