//! The axis-aligned box [min, max] of object space (`type = "box"`). GPU twin:
//! glsl/common/shapes/box.glsl.
//!
//! Parts: 2·axis for the face at `min[axis]`, 2·axis + 1 for the face at `max[axis]`.
//! Packed: a = min, b = max, in world space when the transform is the identity.

use glam::{Affine3A, DVec3, Vec3};

use super::{non_identity, v4, Crossing, Kind, Packed};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    pub min: Vec3,
    pub max: Vec3,
}

impl Cuboid {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.min, self.max)
    }

    /// The slab test (Kay & Kajiya 1986): entry and exit with the faces they cross.
    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        let (lo, hi) = (self.min.as_dvec3(), self.max.as_dvec3());
        let mut near = Crossing {
            t: f64::NEG_INFINITY,
            part: 0,
        };
        let mut far = Crossing {
            t: f64::INFINITY,
            part: 0,
        };
        for a in 0..3 {
            if d[a] == 0.0 {
                if o[a] < lo[a] || o[a] > hi[a] {
                    return Vec::new();
                }
                continue;
            }
            let t_lo = (lo[a] - o[a]) / d[a];
            let t_hi = (hi[a] - o[a]) / d[a];
            let (enter, exit) = if t_lo < t_hi {
                ((t_lo, 2 * a as u32), (t_hi, 2 * a as u32 + 1))
            } else {
                ((t_hi, 2 * a as u32 + 1), (t_lo, 2 * a as u32))
            };
            if enter.0 > near.t {
                near = Crossing {
                    t: enter.0,
                    part: enter.1,
                };
            }
            if exit.0 < far.t {
                far = Crossing {
                    t: exit.0,
                    part: exit.1,
                };
            }
        }
        if near.t <= far.t && near.t.is_finite() && far.t.is_finite() {
            vec![near, far]
        } else {
            Vec::new()
        }
    }

    pub fn normal(&self, part: u32) -> DVec3 {
        let mut n = DVec3::ZERO;
        n[(part / 2) as usize] = if part.is_multiple_of(2) { -1.0 } else { 1.0 };
        n
    }

    pub fn pack(&self, transform: Affine3A) -> Packed {
        Packed::new(
            Kind::Box,
            [v4(self.min, 0.0), v4(self.max, 0.0), [0.0; 4], [0.0; 4]],
            non_identity(transform),
        )
    }
}
