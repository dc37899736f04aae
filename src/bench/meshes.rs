//! The suite's meshes: the ones read from files and the procedural bumpy tori.

use std::path::PathBuf;

use glam::Vec3;

use super::{BenchOptions, PROCEDURAL_BASE_TRIANGLES};
use crate::scene::Mesh;
use crate::Result;

/// The meshes of the suite that are read from files, under [`BenchOptions::mesh_dir`].
const FILE_MESHES: [(&str, &str); 2] = [("bunny", "bunny.obj"), ("dragon", "dragon.obj.gz")];

/// Where a mesh of the suite comes from.
pub(super) enum MeshSource {
    File(PathBuf),
    Torus(usize),
}

impl MeshSource {
    /// Reads or generates the mesh.
    pub(super) fn load(self) -> Result<Mesh> {
        Ok(match self {
            MeshSource::File(path) => Mesh::load(&path)?,
            MeshSource::Torus(triangles) => torus(triangles),
        })
    }
}

/// The suite's meshes: the file meshes, then tori from 50 k triangles growing ×4 up to
/// `max_triangles` (one torus of `max_triangles` when that is below 50 k).
pub(super) fn mesh_list(options: &BenchOptions) -> Vec<(String, MeshSource)> {
    let mut list: Vec<(String, MeshSource)> = FILE_MESHES
        .iter()
        .map(|(name, file)| {
            (
                name.to_string(),
                MeshSource::File(options.mesh_dir.join(file)),
            )
        })
        .collect();
    let mut size = PROCEDURAL_BASE_TRIANGLES.min(options.max_triangles);
    while size <= options.max_triangles {
        list.push((
            format!("torus-{}", short_count(size)),
            MeshSource::Torus(size),
        ));
        size *= 4;
    }
    list
}

/// `50000` → `50k`, `3200000` → `3.2M`.
pub(super) fn short_count(n: usize) -> String {
    let trim = |x: f64| {
        let s = format!("{x:.1}");
        s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
    };
    if n >= 1_000_000 {
        format!("{}M", trim(n as f64 / 1e6))
    } else if n >= 1_000 {
        format!("{}k", trim(n as f64 / 1e3))
    } else {
        n.to_string()
    }
}

/// A bumpy torus around the z axis with about `triangles` triangles (exactly `2 · nu · nv`, with
/// `nu = 2 nv` segments around the ring and `nv` around the tube), major radius 1, tube radius
/// 0.35 modulated by ±15 %: a smooth, closed, evenly tessellated surface whose triangle count
/// can be scaled freely. The tube has at least 3 segments (so at least 36 triangles): with 2 it
/// would be a flat, doubly covered annulus.
pub fn torus(triangles: usize) -> Mesh {
    let nv = ((triangles as f64 / 4.0).sqrt().round() as usize).max(3);
    let nu = 2 * nv;
    let tau = std::f32::consts::TAU;
    let mut positions = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        let u = tau * i as f32 / nu as f32;
        for j in 0..nv {
            let v = tau * j as f32 / nv as f32;
            let tube = 0.35 * (1.0 + 0.15 * (7.0 * u).sin() * (5.0 * v).sin());
            let ring = 1.0 + tube * v.cos();
            positions.push(Vec3::new(ring * u.cos(), ring * u.sin(), tube * v.sin()));
        }
    }
    let index = |i: usize, j: usize| ((i % nu) * nv + j % nv) as u32;
    let mut tris = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (
                index(i, j),
                index(i + 1, j),
                index(i + 1, j + 1),
                index(i, j + 1),
            );
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    Mesh {
        positions,
        normals: Vec::new(),
        triangles: tris,
        triangle_materials: Vec::new(),
        materials: Vec::new(),
        material_names: Vec::new(),
        degenerate_triangles: 0,
    }
}
