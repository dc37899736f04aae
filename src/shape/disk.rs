//! A flat disk of `radius` around `center` facing `normal`, with a hole of `hole_radius` (an
//! annulus when it is positive; points at distance below it are not on the disk). GPU twin:
//! glsl/common/shapes/disk.glsl.
//!
//! Packed in its canonical frame (centre at the origin, normal +z): a = (radius, hole_radius),
//! with the frame's map composed into the transform.

use glam::{Affine3A, DVec3, Vec3};

use super::{disk_bounds, frame, Crossing, Kind, Packed};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disk {
    pub center: Vec3,
    /// Unit length.
    pub normal: Vec3,
    pub radius: f32,
    pub hole_radius: f32,
}

impl Disk {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        disk_bounds(self.center, self.normal, self.radius)
    }

    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        let n = self.normal.as_dvec3();
        let c = self.center.as_dvec3();
        let denom = n.dot(d);
        if denom == 0.0 {
            return Vec::new();
        }
        let t = (n.dot(c) - n.dot(o)) / denom;
        let r2 = (o + t * d - c).length_squared();
        let (r, h) = (self.radius as f64, self.hole_radius as f64);
        if r2 <= r * r && r2 >= h * h {
            vec![Crossing { t, part: 0 }]
        } else {
            Vec::new()
        }
    }

    pub fn pack(&self, transform: Affine3A) -> Packed {
        let (u, v) = frame(self.normal);
        let canonical =
            Affine3A::from_cols(u.into(), v.into(), self.normal.into(), self.center.into());
        Packed::new(
            Kind::Disk,
            [
                [self.radius, self.hole_radius, 0.0, 0.0],
                [0.0; 4],
                [0.0; 4],
                [0.0; 4],
            ],
            Some(transform * canonical),
        )
    }
}
