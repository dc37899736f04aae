//! The one CPU reference of the kernels' geometry, in two layers:
//!
//! - this module, the exact layer: the GPU's ray–object math in f64 over the shape units of
//!   [`crate::shape`], and brute-force scene queries — what the kernels' hits, distances and
//!   normals are tested against;
//! - [`mirror`], an f32 mirror of the kernels' walk and queries, which finds the same cells,
//!   tests and hits as the GPU and so checks its per-pixel cost counts exactly.

pub mod mirror;

use glam::{DMat4, DVec3, Mat4};

use crate::scene::{Object, Scene, Shape};
use crate::shape::{plane, sphere, Crossing};

/// Nearest intersection in (tmin, tmax) with a sphere.
pub fn intersect_sphere(
    o: DVec3,
    d: DVec3,
    center: DVec3,
    radius: f64,
    tmin: f64,
    tmax: f64,
) -> Option<f64> {
    sphere::roots(o, d, center, radius)
        .into_iter()
        .find(|&t| t > tmin && t < tmax)
}

/// Intersection in (tmin, tmax) with the plane `normal·p = offset`.
pub fn intersect_plane(
    o: DVec3,
    d: DVec3,
    normal: DVec3,
    offset: f64,
    tmin: f64,
    tmax: f64,
) -> Option<f64> {
    plane::root(o, d, normal, offset).filter(|&t| t > tmin && t < tmax)
}

pub use crate::shape::triangle::intersect as intersect_triangle;

/// The inverse of an object's transform, in f64: world to object space.
fn world_to_object(object: &Object) -> DMat4 {
    Mat4::from(object.transform).as_dmat4().inverse()
}

/// Every crossing of the world-space line `o + t·d` with an analytic object's surface, in
/// increasing t (empty for meshes). The line goes into object space by M⁻¹, direction not
/// normalised, so t is the same in both spaces.
pub fn object_crossings(object: &Object, o: DVec3, d: DVec3) -> Vec<Crossing> {
    let inverse = world_to_object(object);
    object
        .shape
        .crossings(inverse.transform_point3(o), inverse.transform_vector3(d))
}

/// The nearest crossing in (tmin, tmax) of an analytic object: (t, part).
pub fn object_hit(object: &Object, o: DVec3, d: DVec3, tmin: f64, tmax: f64) -> Option<(f64, u32)> {
    object_crossings(object, o, d)
        .into_iter()
        .find(|c| c.t > tmin && c.t < tmax)
        .map(|c| (c.t, c.part))
}

/// The outward unit normal, in world space, of part `part` of an object at the world point
/// `p`: the object-space normal brought back by (M⁻¹)ᵀ.
pub fn world_normal(object: &Object, p: DVec3, part: u32) -> DVec3 {
    let inverse = world_to_object(object);
    let n = object.shape.normal(inverse.transform_point3(p), part);
    inverse.transpose().transform_vector3(n).normalize_or_zero()
}

/// Nearest hit of one object in (tmin, tmax).
pub fn intersect_object(object: &Object, o: DVec3, d: DVec3, tmin: f64, tmax: f64) -> Option<f64> {
    object_hit(object, o, d, tmin, tmax).map(|(t, _)| t)
}

/// A hit found by [`scene_closest_hit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneHit {
    pub object: usize,
    /// Triangle index within a mesh; for other objects the part of the surface hit (a box
    /// face, a cylinder cap; see [`crate::shape`]).
    pub primitive: usize,
    pub t: f64,
    pub u: f64,
    pub v: f64,
}

/// Brute-force closest hit over every object and every mesh triangle, in f64; `d` need not be
/// unit length and t is in its units. Mesh rays go into object space by the inverse transform.
pub fn scene_closest_hit(scene: &Scene, o: DVec3, d: DVec3, tmax: f64) -> Option<SceneHit> {
    let mut best: Option<SceneHit> = None;
    for (i, object) in scene.objects.iter().enumerate() {
        let limit = best.map_or(tmax, |h| h.t);
        if let Shape::Mesh { mesh, .. } = object.shape {
            let Some(mesh) = scene.meshes.get(mesh as usize) else {
                continue;
            };
            let inverse = world_to_object(object);
            let lo = inverse.transform_point3(o);
            let ld = inverse.transform_vector3(d);
            for (k, tri) in mesh.triangles.iter().enumerate() {
                let limit = best.map_or(tmax, |h| h.t);
                let v = tri.map(|idx| mesh.positions[idx as usize].as_dvec3());
                if let Some((t, u, w)) = intersect_triangle(lo, ld, v, 0.0, limit) {
                    best = Some(SceneHit {
                        object: i,
                        primitive: k,
                        t,
                        u,
                        v: w,
                    });
                }
            }
        } else if let Some((t, part)) = object_hit(object, o, d, 0.0, limit) {
            best = Some(SceneHit {
                object: i,
                primitive: part as usize,
                t,
                u: 0.0,
                v: 0.0,
            });
        }
    }
    best
}

/// The closest hit over all objects: (object index, t).
pub fn closest_hit(objects: &[Object], o: DVec3, d: DVec3) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for (i, object) in objects.iter().enumerate() {
        let tmax = best.map_or(f64::INFINITY, |(_, t)| t);
        if let Some(t) = intersect_object(object, o, d, 0.0, tmax) {
            best = Some((i, t));
        }
    }
    best
}
