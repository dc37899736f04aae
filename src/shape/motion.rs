//! Motion blur: where a moving object is at a time of the shutter.
//!
//! An object with a [`Motion`] is at its own transform M at time 0 and has moved by the motion's
//! full translation and rotation at time 1. In between (and, extrapolated, outside [0, 1]) it is
//! at
//!
//! ```text
//! M(t)·x = R(t·θ)·(M·x − c) + c + t·v
//! ```
//!
//! with v the translation, R(t·θ) the rotation by the fraction t of the angle θ about the unit
//! axis (world axes, right-handed) and c the object's origin, the point M maps 0 to. A CSG moves
//! all its leaves by its own motion and origin; the kernels apply the inverse, the world-space
//! ray moved back to time 0, before M⁻¹ (glsl/common/motion.glsl).

use glam::{Affine3A, DAffine3, DMat3, DVec3, Vec3};

/// How an object moves over the shutter: what it reaches at time 1, relative to time 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// Translation v reached at time 1 (world space).
    pub translate: Vec3,
    /// Unit rotation axis (world space); +y when there is no rotation.
    pub axis: Vec3,
    /// Rotation angle θ reached at time 1, in radians (not reduced: 720° is two turns).
    pub radians: f32,
}

impl Motion {
    /// The map from where the object is at time 0 to where it is at time `t`, for an object
    /// whose origin is `origin`: `p ↦ R(t·θ)·(p − c) + c + t·v` (in f64, then rounded).
    pub fn displacement(&self, origin: Vec3, t: f32) -> Affine3A {
        let d = self.displacement_f64(origin.as_dvec3(), t as f64);
        Affine3A::from_mat3_translation(d.matrix3.as_mat3(), d.translation.as_vec3())
    }

    /// [`Motion::displacement`] in f64.
    pub fn displacement_f64(&self, origin: DVec3, t: f64) -> DAffine3 {
        let rotation = DMat3::from_axis_angle(self.axis.as_dvec3(), t * self.radians as f64);
        let translation = origin + t * self.translate.as_dvec3() - rotation * origin;
        DAffine3::from_mat3_translation(rotation, translation)
    }

    /// World bounds containing the object at every time in `[t0, t1]`, from its world bounds
    /// `(lo, hi)` at time 0 and its `origin`: with a rotation, the box around the ball about
    /// the origin that holds every rotation of the time-0 box; that box swept along the
    /// translation from `t0·v` to `t1·v` (a straight segment, so its ends bound it).
    pub fn swept_bounds(
        &self,
        origin: Vec3,
        (lo, hi): (Vec3, Vec3),
        [t0, t1]: [f32; 2],
    ) -> (Vec3, Vec3) {
        let (lo, hi) = if self.radians != 0.0 && (t0 != 0.0 || t1 != 0.0) {
            let far = (lo - origin).abs().max((hi - origin).abs());
            // Rounded up so that every rotated point lies inside despite f32 rounding.
            let r = far.length() * (1.0 + 1e-6);
            (origin - Vec3::splat(r), origin + Vec3::splat(r))
        } else {
            (lo, hi)
        };
        let (a, b) = (t0 * self.translate, t1 * self.translate);
        (lo + a.min(b), hi + a.max(b))
    }
}

/// The rigid displacement of a time as the kernels read it: a record of the instance array
/// (rows `world_to_object`): (v, θ), (c, 0), (axis, 0).
pub fn motion_rows(motion: &Motion, origin: Vec3) -> [[f32; 4]; 3] {
    let (v, a) = (motion.translate, motion.axis);
    [
        [v.x, v.y, v.z, motion.radians],
        [origin.x, origin.y, origin.z, 0.0],
        [a.x, a.y, a.z, 0.0],
    ]
}
