//! Test scenes and independent references: random triangle soups,
//! the bunny, an f64 Möller–Trumbore intersector and a clipping overlap oracle.

use std::path::PathBuf;

use glam::{DVec3, Vec3};

use crate::accel::{Grid, Triangles};

/// A ray segment `origin + t * dir`, `t` in `[tmin, tmax]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    /// Need not be normalised.
    pub dir: Vec3,
    pub tmin: f32,
    pub tmax: f32,
}

pub use crate::rng::Rng;

/// A triangle mesh owned by a test.
#[derive(Clone, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn prims(&self) -> Triangles<'_> {
        Triangles {
            positions: &self.positions,
            triangles: &self.triangles,
        }
    }

    pub fn push(&mut self, v: [Vec3; 3]) {
        let base = self.positions.len() as u32;
        self.positions.extend(v);
        self.triangles.push([base, base + 1, base + 2]);
    }

    pub fn vertices(&self, i: usize) -> [Vec3; 3] {
        self.triangles[i].map(|v| self.positions[v as usize])
    }
}

/// `n` triangles whose centers are uniform in `[0, 1]^3` and whose vertices lie within `size` of
/// their center on each axis.
pub fn soup(seed: u64, n: usize, size: f32) -> Mesh {
    let mut rng = Rng::seeded(seed);
    let mut mesh = Mesh::default();
    for _ in 0..n {
        let center = rng.in_box(Vec3::ZERO, Vec3::ONE);
        let mut vertex = || center + rng.in_box(Vec3::splat(-size), Vec3::splat(size));
        mesh.push([vertex(), vertex(), vertex()]);
    }
    mesh
}

/// The Stanford bunny shipped in scenes/meshes (3674 triangles).
pub fn bunny() -> Option<Mesh> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/meshes/bunny.obj");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut mesh = Mesh::default();
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let c: Vec<f32> = words.map(|w| w.parse().unwrap()).collect();
                mesh.positions.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let f: Vec<u32> = words.map(|w| w.parse::<u32>().unwrap() - 1).collect();
                mesh.triangles.push([f[0], f[1], f[2]]);
            }
            _ => {}
        }
    }
    Some(mesh)
}

/// Möller & Trumbore, "Fast, Minimum Storage Ray/Triangle Intersection" (1997), in f64, edges
/// inclusive; the distance is rounded to f32 and kept if within `[tmin, tmax]`.
pub fn intersect_triangle(v: [Vec3; 3], ray: &Ray) -> Option<f32> {
    let [v0, v1, v2] = v.map(|p| p.as_dvec3());
    let (origin, dir) = (ray.origin.as_dvec3(), ray.dir.as_dvec3());
    let (e1, e2) = (v1 - v0, v2 - v0);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let s = origin - v0;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = dir.dot(q) / det;
    if u < 0.0 || v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = (e2.dot(q) / det) as f32;
    (t >= ray.tmin && t <= ray.tmax).then_some(t)
}

/// Independent overlap oracle: Sutherland–Hodgman clipping of the triangle by the six planes of
/// the closed box; they overlap iff something is left.
pub fn clip_overlap(v: [Vec3; 3], lo: DVec3, hi: DVec3) -> bool {
    let mut polygon: Vec<DVec3> = v.iter().map(|p| p.as_dvec3()).collect();
    for a in 0..3 {
        for (sign, bound) in [(1.0, lo[a]), (-1.0, hi[a])] {
            // Keep the side where sign * (p[a] - bound) >= 0.
            let dist = |p: DVec3| sign * (p[a] - bound);
            let mut kept = Vec::new();
            for i in 0..polygon.len() {
                let (p, q) = (polygon[i], polygon[(i + 1) % polygon.len()]);
                let (dp, dq) = (dist(p), dist(q));
                if dp >= 0.0 {
                    kept.push(p);
                }
                if (dp >= 0.0) != (dq >= 0.0) {
                    let mut x = p + (q - p) * (dp / (dp - dq));
                    x[a] = bound;
                    kept.push(x);
                }
            }
            polygon = kept;
            if polygon.is_empty() {
                return false;
            }
        }
    }
    true
}

/// Exact box of cell `c` (f64, no margin).
pub fn cell_box(grid: &Grid, c: [u32; 3]) -> (DVec3, DVec3) {
    let i = DVec3::from_array(c.map(f64::from));
    let (min, size) = (grid.min.as_dvec3(), grid.cell_size.as_dvec3());
    (min + i * size, min + (i + 1.0) * size)
}

/// All cells of the grid, as coordinates.
pub fn all_cells(grid: &Grid) -> impl Iterator<Item = [u32; 3]> + '_ {
    let [nx, ny, nz] = grid.resolution;
    (0..nz).flat_map(move |z| (0..ny).flat_map(move |y| (0..nx).map(move |x| [x, y, z])))
}
