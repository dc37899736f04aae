//! The plane through `point` with unit `normal` (its front side). GPU twin:
//! glsl/common/shapes/plane.glsl.
//!
//! Packed: a = (unit normal, offset) of n·p = offset, in world space (an affine map takes a
//! plane to a plane).

use glam::{Affine3A, DVec3, Vec3};

use super::{v4, Crossing, Kind, Packed};

/// Where the line crosses the plane `normal·p = offset`; `None` when parallel to it.
pub fn root(o: DVec3, d: DVec3, normal: DVec3, offset: f64) -> Option<f64> {
    let denom = normal.dot(d);
    (denom != 0.0).then(|| (offset - normal.dot(o)) / denom)
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub point: Vec3,
    pub normal: Vec3,
}

impl Plane {
    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        let n = self.normal.as_dvec3();
        root(o, d, n, n.dot(self.point.as_dvec3()))
            .map(|t| Crossing { t, part: 0 })
            .into_iter()
            .collect()
    }

    /// The plane in world space.
    pub fn transformed(&self, transform: Affine3A) -> Plane {
        let normal = transform.matrix3.inverse().transpose() * self.normal;
        Plane {
            point: transform.transform_point3(self.point),
            normal: normal.normalize(),
        }
    }

    pub fn pack(&self, transform: Affine3A) -> Packed {
        let w = self.transformed(transform);
        Packed::new(
            Kind::Plane,
            [
                v4(w.normal, w.normal.dot(w.point)),
                [0.0; 4],
                [0.0; 4],
                [0.0; 4],
            ],
            None,
        )
    }
}
