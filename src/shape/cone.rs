//! The capped cone frustum from `base` (radius `base_radius`) to `cap` (radius `cap_radius`);
//! `open` leaves out the end caps, and an end of radius 0 is a point. GPU twin:
//! glsl/common/shapes/cone.glsl.
//!
//! Parts: 0 the side, 1 the cap at `base`, 2 the cap at `cap`.
//! Packed in its canonical frame (axis z from 0 to 1, x and y across it in object-space
//! units): a = (base_radius, cap_radius, open), with the frame's map composed into the
//! transform.

use glam::{Affine3A, DVec3, Vec3};

use super::cylinder::{axis, cap_crossings, radial, sorted};
use super::{axis_frame, disk_bounds, quadratic_roots, Crossing, Kind, Packed};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub base: Vec3,
    pub base_radius: f32,
    pub cap: Vec3,
    pub cap_radius: f32,
    pub open: bool,
}

impl Cone {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let w = (self.cap - self.base).normalize();
        let (a_lo, a_hi) = disk_bounds(self.base, w, self.base_radius);
        let (b_lo, b_hi) = disk_bounds(self.cap, w, self.cap_radius);
        (a_lo.min(b_lo), a_hi.max(b_hi))
    }

    /// (radius at h = 0, its change per unit of h).
    fn profile(&self, length: f64) -> (f64, f64) {
        let r0 = self.base_radius as f64;
        (r0, (self.cap_radius as f64 - r0) / length)
    }

    pub fn implicit_side(&self, p: DVec3) -> f64 {
        let (b, w, length) = axis(self.base, self.cap);
        let (r0, k) = self.profile(length);
        let q = p - b;
        let r = r0 + k * q.dot(w);
        radial(q, w).length_squared() - r * r
    }

    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        let (b, w, length) = axis(self.base, self.cap);
        let (r0, k) = self.profile(length);
        let q = o - b;
        let (qr, dr) = (radial(q, w), radial(d, w));
        // |radial(t)|² = (r0 + k·h(t))² with h(t) = h0 + t·hd.
        let (h0, hd) = (q.dot(w), d.dot(w));
        let r_at_0 = r0 + k * h0;
        let a = dr.dot(dr) - k * k * hd * hd;
        let bq = 2.0 * (qr.dot(dr) - r_at_0 * k * hd);
        let c = qr.dot(qr) - r_at_0 * r_at_0;
        let mut out: Vec<Crossing> = quadratic_roots(a, bq, c)
            .into_iter()
            .filter(|&t| (0.0..=length).contains(&(h0 + t * hd)))
            .map(|t| Crossing { t, part: 0 })
            .collect();
        if !self.open {
            let radii = (self.base_radius as f64, self.cap_radius as f64);
            cap_crossings((b, w, length), radii, o, d, &mut out);
        }
        sorted(out)
    }

    pub fn normal(&self, p: DVec3, part: u32) -> DVec3 {
        let (b, w, length) = axis(self.base, self.cap);
        match part {
            1 => -w,
            2 => w,
            _ => {
                let (r0, k) = self.profile(length);
                let q = p - b;
                radial(q, w) - (r0 + k * q.dot(w)) * k * w
            }
        }
    }

    pub fn pack(&self, transform: Affine3A) -> Packed {
        Packed::new(
            Kind::Cone,
            [
                [
                    self.base_radius,
                    self.cap_radius,
                    self.open as u32 as f32,
                    0.0,
                ],
                [0.0; 4],
                [0.0; 4],
                [0.0; 4],
            ],
            Some(transform * axis_frame(self.base, self.cap)),
        )
    }
}
