//! CPU reference of the GPU's ray–object math, in f64: what the kernels' results are tested
//! against (glsl/common/intersect.glsl holds the f32 GPU twin).

use glam::DVec3;

use crate::scene::{Object, Scene, Shape};

/// Nearest intersection in (tmin, tmax) with a sphere.
pub fn intersect_sphere(
    o: DVec3,
    d: DVec3,
    center: DVec3,
    radius: f64,
    tmin: f64,
    tmax: f64,
) -> Option<f64> {
    let oc = o - center;
    let a = d.dot(d);
    let b = oc.dot(d);
    let c = oc.dot(oc) - radius * radius;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    [(-b - s) / a, (-b + s) / a]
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
    let denom = normal.dot(d);
    if denom == 0.0 {
        return None;
    }
    let t = (offset - normal.dot(o)) / denom;
    (t > tmin && t < tmax).then_some(t)
}

/// Intersection in (tmin, tmax) with a triangle: (t, u, v), barycentrics of v1 and v2.
pub fn intersect_triangle(
    o: DVec3,
    d: DVec3,
    v: [DVec3; 3],
    tmin: f64,
    tmax: f64,
) -> Option<(f64, f64, f64)> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let s = o - v[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let w = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= 0.0 && w >= 0.0 && u + w <= 1.0 && t > tmin && t < tmax).then_some((t, u, w))
}

/// Nearest hit of one object in (tmin, tmax).
pub fn intersect_object(object: &Object, o: DVec3, d: DVec3, tmin: f64, tmax: f64) -> Option<f64> {
    match object.shape {
        Shape::Sphere { center, radius } => {
            intersect_sphere(o, d, center.as_dvec3(), radius as f64, tmin, tmax)
        }
        Shape::Plane { point, normal } => {
            let n = normal.as_dvec3();
            intersect_plane(o, d, n, n.dot(point.as_dvec3()), tmin, tmax)
        }
        Shape::Triangle { vertices } => {
            intersect_triangle(o, d, vertices.map(|v| v.as_dvec3()), tmin, tmax).map(|(t, _, _)| t)
        }
        // Meshes need the scene's mesh data: see `scene_closest_hit`.
        Shape::Mesh { .. } => None,
    }
}

/// A hit found by [`scene_closest_hit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneHit {
    pub object: usize,
    /// Triangle index within the mesh; 0 for other objects.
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
        if let Shape::Mesh {
            mesh, transform, ..
        } = object.shape
        {
            let Some(mesh) = scene.meshes.get(mesh as usize) else {
                continue;
            };
            let inverse = glam::Mat4::from(transform).as_dmat4().inverse();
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
        } else if let Shape::Triangle { vertices } = object.shape {
            if let Some((t, u, w)) =
                intersect_triangle(o, d, vertices.map(|v| v.as_dvec3()), 0.0, limit)
            {
                best = Some(SceneHit {
                    object: i,
                    primitive: 0,
                    t,
                    u,
                    v: w,
                });
            }
        } else if let Some(t) = intersect_object(object, o, d, 0.0, limit) {
            best = Some(SceneHit {
                object: i,
                primitive: 0,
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
