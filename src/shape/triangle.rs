//! A triangle; its front side is the one from which the vertices run counter-clockwise. GPU
//! twin: glsl/common/shapes/triangle.glsl (the watertight test of Woop, Benthin & Wald 2013).
//!
//! Packed: a, b, c = the vertices in world space (an affine map takes a triangle to a
//! triangle).

use glam::{Affine3A, DVec3, Vec3};

use super::{v4, Crossing, Kind, Packed};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    pub vertices: [Vec3; 3],
}

/// Möller & Trumbore 1997, "Fast, Minimum Storage Ray/Triangle Intersection", in f64: the hit
/// (t, u, v) in (tmin, tmax) with the barycentrics u, v of v1 and v2, edges inclusive.
pub fn intersect(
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

impl Triangle {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let [a, b, c] = self.vertices;
        (a.min(b).min(c), a.max(b).max(c))
    }

    fn dvertices(&self) -> [DVec3; 3] {
        self.vertices.map(|v| v.as_dvec3())
    }

    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        intersect(o, d, self.dvertices(), f64::NEG_INFINITY, f64::INFINITY)
            .map(|(t, _, _)| Crossing { t, part: 0 })
            .into_iter()
            .collect()
    }

    pub fn normal(&self) -> DVec3 {
        let [a, b, c] = self.dvertices();
        (b - a).cross(c - a)
    }

    pub fn pack(&self, transform: Affine3A) -> Packed {
        let [a, b, c] = self
            .vertices
            .map(|v| v4(transform.transform_point3(v), 0.0));
        Packed::new(Kind::Triangle, [a, b, c, [0.0; 4]], None)
    }
}
