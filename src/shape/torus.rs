//! The torus around the object-space y axis in the xz plane, centred at the origin:
//! (|p|² + R² − r²)² − 4R²(x² + z²) = 0 with major radius R and minor radius r (0 < r < R).
//! GPU twin: glsl/common/shapes/torus.glsl.
//!
//! The ray's quartic is solved on the part of the line inside the bounding sphere, from its
//! entry point along the unit direction, which keeps the coefficients small ([`super::poly`]).
//! Packed in its canonical frame (R = 1): a = (r / R), with the scale composed into the
//! transform.

use glam::{Affine3A, DVec3, Vec3};

use super::{poly, Crossing, Kind, Packed};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Torus {
    pub major_radius: f32,
    pub minor_radius: f32,
}

impl Torus {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let (big, small) = (self.major_radius, self.minor_radius);
        let e = Vec3::new(big + small, small, big + small);
        (-e, e)
    }

    pub fn implicit(&self, p: DVec3) -> f64 {
        let (big, small) = (self.major_radius as f64, self.minor_radius as f64);
        let k = p.length_squared() + big * big - small * small;
        k * k - 4.0 * big * big * (p.x * p.x + p.z * p.z)
    }

    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        let (big, small) = (self.major_radius as f64, self.minor_radius as f64);
        let len = d.length();
        if len == 0.0 {
            return Vec::new();
        }
        let u = d / len;
        // The chord of the bounding sphere (slightly enlarged, so that the roots lie inside).
        let bound = (big + small) * (1.0 + 1e-6);
        let mid = -o.dot(u);
        let perp2 = (o + mid * u).length_squared();
        if perp2 >= bound * bound {
            return Vec::new();
        }
        let half = (bound * bound - perp2).sqrt();
        let s0 = mid - half;
        let p0 = o + s0 * u;
        let m = p0.dot(u);
        let k = p0.length_squared() + big * big - small * small;
        let r2 = 4.0 * big * big;
        let c = [
            k * k - r2 * (p0.x * p0.x + p0.z * p0.z),
            4.0 * m * k - 2.0 * r2 * (p0.x * u.x + p0.z * u.z),
            4.0 * m * m + 2.0 * k - r2 * (u.x * u.x + u.z * u.z),
            4.0 * m,
            1.0,
        ];
        poly::roots_in(&c, 0.0, 2.0 * half)
            .into_iter()
            .map(|s| Crossing {
                t: (s0 + s) / len,
                part: 0,
            })
            .collect()
    }

    pub fn normal(&self, p: DVec3) -> DVec3 {
        let (big, small) = (self.major_radius as f64, self.minor_radius as f64);
        let k = p.length_squared() + big * big - small * small;
        4.0 * k * p - 8.0 * big * big * DVec3::new(p.x, 0.0, p.z)
    }

    pub fn pack(&self, transform: Affine3A) -> Packed {
        Packed::new(
            Kind::Torus,
            [
                [self.minor_radius / self.major_radius, 0.0, 0.0, 0.0],
                [0.0; 4],
                [0.0; 4],
                [0.0; 4],
            ],
            Some(transform * Affine3A::from_scale(Vec3::splat(self.major_radius))),
        )
    }
}
