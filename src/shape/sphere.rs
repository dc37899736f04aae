//! The sphere |p − center| = radius. GPU twin: glsl/common/shapes/sphere.glsl.
//!
//! Packed: a = (center, radius), in world space when the transform is a similarity (it then
//! maps the sphere to a sphere), else in object space with the transform.

use glam::{Affine3A, DVec3, Vec3};

use super::{quadratic_roots, v4, Crossing, Kind, Packed};

/// Both roots of |o + t·d − center|² = radius², in increasing order.
pub fn roots(o: DVec3, d: DVec3, center: DVec3, radius: f64) -> Vec<f64> {
    let oc = o - center;
    quadratic_roots(d.dot(d), 2.0 * oc.dot(d), oc.dot(oc) - radius * radius)
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
}

impl Sphere {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let r = Vec3::splat(self.radius);
        (self.center - r, self.center + r)
    }

    pub fn implicit(&self, p: DVec3) -> f64 {
        let r = self.radius as f64;
        (p - self.center.as_dvec3()).length_squared() - r * r
    }

    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        roots(o, d, self.center.as_dvec3(), self.radius as f64)
            .into_iter()
            .map(|t| Crossing { t, part: 0 })
            .collect()
    }

    pub fn normal(&self, p: DVec3) -> DVec3 {
        p - self.center.as_dvec3()
    }

    pub fn pack(&self, transform: Affine3A) -> Packed {
        match similarity_scale(transform) {
            Some(s) => Packed::new(
                Kind::Sphere,
                [
                    v4(transform.transform_point3(self.center), s * self.radius),
                    [0.0; 4],
                    [0.0; 4],
                    [0.0; 4],
                ],
                None,
            ),
            None => Packed::new(
                Kind::Sphere,
                [v4(self.center, self.radius), [0.0; 4], [0.0; 4], [0.0; 4]],
                Some(transform),
            ),
        }
    }
}

/// The scale of a similarity transform (a rotation or reflection times a uniform scale, plus a
/// translation): its columns are orthogonal and of one length, to f32 precision.
fn similarity_scale(transform: Affine3A) -> Option<f32> {
    let m = transform.matrix3;
    let cols = [m.x_axis, m.y_axis, m.z_axis];
    let s = cols[0].length();
    let tol = 4.0 * f32::EPSILON * s;
    let same_length = cols.iter().all(|c| (c.length() - s).abs() <= tol);
    let orthogonal = (cols[0].dot(cols[1])).abs() <= tol * s
        && (cols[0].dot(cols[2])).abs() <= tol * s
        && (cols[1].dot(cols[2])).abs() <= tol * s;
    (same_length && orthogonal && s > 0.0).then_some(s)
}
