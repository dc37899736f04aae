//! The capped cylinder of `radius` from `base` to `cap`; `open` leaves out the two end caps.
//! GPU twin: glsl/common/shapes/cylinder.glsl.
//!
//! Parts: 0 the side, 1 the cap at `base`, 2 the cap at `cap`.
//! Packed in its canonical frame (axis z from 0 to 1, x and y across it in object-space
//! units): a = (radius, open), with the frame's map composed into the transform.

use glam::{Affine3A, DVec3, Vec3};

use super::{axis_frame, disk_bounds, quadratic_roots, Crossing, Kind, Packed};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    pub base: Vec3,
    pub cap: Vec3,
    pub radius: f32,
    pub open: bool,
}

/// The axis of a cylinder or cone: (base, unit direction, length).
pub(super) fn axis(base: Vec3, cap: Vec3) -> (DVec3, DVec3, f64) {
    let b = base.as_dvec3();
    let a = cap.as_dvec3() - b;
    let length = a.length();
    (b, a / length, length)
}

/// `v` without its component along the unit `w`.
pub(super) fn radial(v: DVec3, w: DVec3) -> DVec3 {
    v - v.dot(w) * w
}

/// The crossings of the line with the end caps of radius `r_base` at h = 0 and `r_cap` at
/// h = `length` (h the distance along the unit axis `w` from `b`), pushed onto `out`.
pub(super) fn cap_crossings(
    (b, w, length): (DVec3, DVec3, f64),
    (r_base, r_cap): (f64, f64),
    o: DVec3,
    d: DVec3,
    out: &mut Vec<Crossing>,
) {
    let hd = d.dot(w);
    if hd == 0.0 {
        return;
    }
    let h0 = (o - b).dot(w);
    for (part, h, r) in [(1, 0.0, r_base), (2, length, r_cap)] {
        if r <= 0.0 {
            continue;
        }
        let t = (h - h0) / hd;
        if radial(o + t * d - b, w).length_squared() <= r * r {
            out.push(Crossing { t, part });
        }
    }
}

/// Sorts crossings by t.
pub(super) fn sorted(mut c: Vec<Crossing>) -> Vec<Crossing> {
    c.sort_by(|a, b| a.t.total_cmp(&b.t));
    c
}

impl Cylinder {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let w = (self.cap - self.base).normalize();
        let (a_lo, a_hi) = disk_bounds(self.base, w, self.radius);
        let (b_lo, b_hi) = disk_bounds(self.cap, w, self.radius);
        (a_lo.min(b_lo), a_hi.max(b_hi))
    }

    pub fn implicit_side(&self, p: DVec3) -> f64 {
        let (b, w, _) = axis(self.base, self.cap);
        let r = self.radius as f64;
        radial(p - b, w).length_squared() - r * r
    }

    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        let (b, w, length) = axis(self.base, self.cap);
        let r = self.radius as f64;
        let (qr, dr) = (radial(o - b, w), radial(d, w));
        let mut out: Vec<Crossing> =
            quadratic_roots(dr.dot(dr), 2.0 * qr.dot(dr), qr.dot(qr) - r * r)
                .into_iter()
                .filter(|&t| (0.0..=length).contains(&(o + t * d - b).dot(w)))
                .map(|t| Crossing { t, part: 0 })
                .collect();
        if !self.open {
            cap_crossings((b, w, length), (r, r), o, d, &mut out);
        }
        sorted(out)
    }

    pub fn normal(&self, p: DVec3, part: u32) -> DVec3 {
        let (b, w, _) = axis(self.base, self.cap);
        match part {
            1 => -w,
            2 => w,
            _ => radial(p - b, w),
        }
    }

    pub fn pack(&self, transform: Affine3A) -> Packed {
        Packed::new(
            Kind::Cylinder,
            [
                [self.radius, self.open as u32 as f32, 0.0, 0.0],
                [0.0; 4],
                [0.0; 4],
                [0.0; 4],
            ],
            Some(transform * axis_frame(self.base, self.cap)),
        )
    }
}
