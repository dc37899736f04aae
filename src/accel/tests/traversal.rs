//! The built grids walked as the kernels walk them (the f32 mirror's `grid_closest`) against
//! brute force over all primitives, with the same f64 Möller–Trumbore intersector on both
//! sides: the same primitive and the bit-identical distance, except where several primitives
//! tie at exactly that distance. This checks the builder's cells and margin against the walk
//! that actually runs.

use glam::Vec3;

use super::scenes::{bunny, intersect_triangle, soup, Mesh, Ray, Rng};
use crate::accel::Grid;
use crate::gpu::GpuGrid;
use crate::reference::mirror::{grid_closest, Cost, GridArrays};

/// A built grid in the arrays the kernels read.
struct Packed {
    grid: GpuGrid,
    cells: Vec<[u32; 2]>,
    references: Vec<u32>,
}

impl Packed {
    fn new(grid: &Grid) -> Packed {
        let (mut cells, mut references) = (Vec::new(), Vec::new());
        let grid = crate::render::geometry::append_grid(grid, &mut cells, &mut references);
        Packed {
            grid,
            cells,
            references,
        }
    }

    fn arrays(&self) -> GridArrays<'_> {
        GridArrays {
            grid: &self.grid,
            cells: &self.cells,
            references: &self.references,
        }
    }

    /// The closest (or, with `any_hit`, the first) hit along `ray`, and its cost.
    fn walk(
        &self,
        ray: &Ray,
        any_hit: bool,
        mut intersect: impl FnMut(u32, &Ray) -> Option<f32>,
    ) -> (Option<(u32, f32)>, Cost) {
        let (o, d) = (ray.origin.to_array(), ray.dir.to_array());
        grid_closest(
            self.arrays(),
            o,
            d,
            ray.tmin,
            ray.tmax,
            any_hit,
            |i, lo, hi| {
                intersect(
                    i,
                    &Ray {
                        tmin: lo,
                        tmax: hi,
                        ..*ray
                    },
                )
            },
        )
    }
}

/// Nearest hit over all triangles, lowest index on ties, and all triangles at that distance.
fn brute_force(mesh: &Mesh, ray: &Ray) -> Option<(u32, f32, Vec<u32>)> {
    let mut best: Option<(u32, f32, Vec<u32>)> = None;
    for i in 0..mesh.triangles.len() {
        let Some(t) = intersect_triangle(mesh.vertices(i), ray) else {
            continue;
        };
        match &mut best {
            Some((_, best_t, ties)) if t == *best_t => ties.push(i as u32),
            Some((_, best_t, _)) if t > *best_t => {}
            _ => best = Some((i as u32, t, vec![i as u32])),
        }
    }
    best
}

/// Rays of every kind the kernel meets, in a fixed mix.
fn rays(grid: &Grid, seed: u64, count: usize) -> Vec<Ray> {
    let mut rng = Rng::seeded(seed);
    let (lo, hi) = (grid.min, grid.max);
    let center = (lo + hi) * 0.5;
    let radius = (hi - lo).length();
    let boundary = |rng: &mut Rng, a: usize| {
        let i = rng.below(grid.resolution[a] as usize + 1) as f32;
        grid.min[a] + i * grid.cell_size[a]
    };
    (0..count)
        .map(|k| {
            let inside = rng.in_box(lo, hi);
            let mut ray = Ray {
                origin: inside,
                dir: rng.direction(),
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            match k % 8 {
                // Starting inside the grid.
                0 => {}
                // From outside, aimed at a point inside.
                1 => {
                    ray.origin = center + rng.direction() * radius * rng.range(0.6, 3.0);
                    ray.dir = (inside - ray.origin).normalize();
                }
                // Axis-parallel, signed zeros included, often on cell boundary planes.
                2 | 3 => {
                    let a = rng.below(3);
                    let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
                    let zero = if rng.unit() < 0.5 { -0.0 } else { 0.0 };
                    ray.dir = Vec3::splat(zero);
                    ray.dir[a] = sign;
                    for b in 0..3 {
                        if b != a && rng.unit() < 0.5 {
                            ray.origin[b] = boundary(&mut rng, b);
                        }
                    }
                    if k % 8 == 3 {
                        ray.origin[a] = center[a] - sign * radius;
                    }
                }
                // Parallel to one axis plane only.
                4 => {
                    ray.dir[rng.below(3)] = 0.0;
                    ray.dir = ray.dir.normalize();
                }
                // Limited segments: tmin > 0 and a finite tmax.
                5 => {
                    ray.tmin = rng.range(0.0, 0.3);
                    ray.tmax = ray.tmin + rng.range(0.0, 0.6) * radius;
                }
                // Mostly missing the grid: from outside, aimed away or past it.
                6 => {
                    ray.origin = center + rng.direction() * radius * rng.range(0.6, 2.0);
                    ray.dir = rng.direction();
                }
                // Unnormalised directions, origin on a cell corner.
                _ => {
                    ray.origin = Vec3::new(
                        boundary(&mut rng, 0),
                        boundary(&mut rng, 1),
                        boundary(&mut rng, 2),
                    );
                    ray.dir *= rng.range(0.01, 100.0);
                }
            }
            ray
        })
        .collect()
}

/// Compares grid and brute force on `count` rays; returns the total counts and hits.
fn compare(mesh: &Mesh, density: f32, seed: u64, count: usize) -> (Cost, usize) {
    let (grid, _) = Grid::build(&mesh.prims(), density);
    let packed = Packed::new(&grid);
    let intersect = |i: u32, ray: &Ray| intersect_triangle(mesh.vertices(i as usize), ray);
    // A 3D-DDA crosses at most one cell boundary per step: nx + ny + nz − 2 cells.
    let max_cells = grid.resolution.iter().sum::<u32>();
    let mut total = Cost::default();
    let mut hits = 0;
    for ray in rays(&grid, seed, count) {
        let expected = brute_force(mesh, &ray);
        let (hit, counts) = packed.walk(&ray, false, intersect);
        let (any, _) = packed.walk(&ray, true, intersect);
        match (&expected, hit) {
            (None, None) => {}
            (Some((prim, t, ties)), Some((got, got_t))) => {
                assert_eq!(got_t, *t, "distance differs on {ray:?}");
                assert!(
                    got == *prim || ties.contains(&got),
                    "hit {got} instead of {prim} on {ray:?}"
                );
                hits += 1;
            }
            _ => panic!("grid {hit:?} vs brute force {expected:?} on {ray:?}"),
        }
        assert_eq!(any.is_some(), hit.is_some(), "any_hit disagrees on {ray:?}");
        assert!(
            counts.cells <= max_cells,
            "{counts:?} for {:?}",
            grid.resolution
        );
        total.cells += counts.cells;
        total.tests += counts.tests;
    }
    (total, hits)
}

#[test]
fn closest_and_any_hit_match_brute_force_on_soups() {
    let scenes = [
        (soup(31, 1500, 0.03), 2.0, 8000),
        (soup(32, 400, 0.2), 4.0, 6000),
        (soup(33, 60, 0.6), 8.0, 6000),
    ];
    for (seed, (mesh, density, count)) in scenes.into_iter().enumerate() {
        let (counts, hits) = compare(&mesh, density, 100 + seed as u64, count);
        assert!(hits > count / 10, "too few hits to mean anything: {hits}");
        eprintln!("soup {seed}: {hits} hits of {count}, {counts:?}");
    }
}

/// Triangles lying in cell boundary planes, or with edges along cell edges: the grid box is fixed
/// by a frame triangle, and a first build tells where the boundaries are; the face triangles then
/// replace as many filler triangles, so the second build has the same cells.
fn boundary_scene() -> Mesh {
    let mut mesh = Mesh::default();
    mesh.push([
        Vec3::ZERO,
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 1.0),
    ]);
    let fillers = soup(34, 600, 0.04);
    for i in 0..fillers.triangles.len() {
        mesh.push(fillers.vertices(i).map(|p| p * 0.8 + Vec3::splat(0.1)));
    }
    let (grid, _) = Grid::build(&mesh.prims(), 2.0);
    let mut rng = Rng::seeded(35);
    let keep = mesh.triangles.len() - 300;
    mesh.triangles.truncate(keep);
    for k in 0..300 {
        let a = k % 3;
        let plane = grid.min[a]
            + (1 + rng.below(grid.resolution[a] as usize - 1)) as f32 * grid.cell_size[a];
        let c = rng.in_box(Vec3::splat(0.15), Vec3::splat(0.85));
        let mut vertex = || {
            let mut p = c + rng.in_box(Vec3::splat(-0.1), Vec3::splat(0.1));
            p[a] = plane;
            p
        };
        let mut tri = [vertex(), vertex(), vertex()];
        if k % 2 == 1 {
            // Tilt: only one edge stays in the plane.
            tri[2][a] += 0.05;
        }
        mesh.push(tri);
    }
    let (again, _) = Grid::build(&mesh.prims(), 2.0);
    assert_eq!(
        (again.min, again.max, again.resolution),
        (grid.min, grid.max, grid.resolution)
    );
    mesh
}

#[test]
fn closest_and_any_hit_match_brute_force_on_cell_faces() {
    let (counts, hits) = compare(&boundary_scene(), 2.0, 300, 6000);
    assert!(hits > 600, "{hits}");
    eprintln!("cell faces: {hits} hits of 6000, {counts:?}");
}

#[test]
fn closest_and_any_hit_match_brute_force_on_bunny() {
    let Some(mesh) = bunny() else { return };
    let (counts, hits) = compare(&mesh, 2.0, 200, 3000);
    eprintln!("bunny: {hits} hits of 3000, {counts:?}");
}

#[test]
fn degenerate_rays_visit_nothing_or_end() {
    let mesh = soup(41, 100, 0.05);
    let (grid, _) = Grid::build(&mesh.prims(), 2.0);
    let packed = Packed::new(&grid);
    let never = |_: u32, _: &Ray| None;
    let inside = (grid.min + grid.max) * 0.5;
    let ray = |origin, dir, tmin, tmax| Ray {
        origin,
        dir,
        tmin,
        tmax,
    };
    // Rays that miss the grid box, or whose segment is empty, visit no cell.
    for r in [
        ray(inside, Vec3::X, 2.0, 1.0),
        ray(Vec3::splat(-10.0), Vec3::X, 0.0, f32::INFINITY),
        ray(Vec3::splat(-10.0), -Vec3::ONE, 0.0, f32::INFINITY),
    ] {
        assert_eq!(packed.walk(&r, false, never).1.cells, 0, "{r:?}");
    }
    // A zero or NaN direction, a tiny component (its reciprocal overflows) or a NaN tmin ends
    // within the walk's cell budget, as in the kernels.
    let budget = grid.resolution.iter().sum::<u32>() + 3;
    for r in [
        ray(inside, Vec3::ZERO, 0.0, f32::INFINITY),
        ray(inside, Vec3::new(f32::NAN, 1.0, 0.0), 0.0, 1.0),
        ray(inside, Vec3::new(1e-45, 0.0, 1.0), 0.0, f32::INFINITY),
        ray(inside, Vec3::X, f32::NAN, 1.0),
    ] {
        let cells = packed.walk(&r, false, never).1.cells;
        assert!((1..=budget).contains(&cells), "{cells} cells for {r:?}");
    }
    // A segment inside one cell visits one cell.
    let r = ray(inside, Vec3::X, 0.0, 0.0);
    assert_eq!(packed.walk(&r, false, never).1.cells, 1);
}
