//! CPU reference traversal of one [`Grid`]: the 3D-DDA of Amanatides & Woo, "A Fast Voxel
//! Traversal Algorithm for Ray Tracing" (Eurographics 1987), in f32, with the same algorithm
//! and tie-breaking as the GPU kernels. It is the builder's reference (its tests check it
//! against brute force). The kernels' own two-level walk — which accumulates `t_max += t_delta`
//! and stops at the walk's end distance — is mirrored step for step, cell and test counts
//! included, by `crate::render::traversal_reference`.
//!
//! The walk, exactly (`inv`, `t_max`, ... are per axis `a`; all arithmetic f32):
//!
//! 1. Rays with a non-finite origin or direction, or a NaN `tmin`/`tmax`, visit no cell.
//! 2. `inv[a] = 1 / dir[a]`. Axis `a` is *parallel* when `inv[a]` is not finite (`dir[a]` is ±0
//!    or so small that its reciprocal overflows). A ray parallel to all three axes visits no cell.
//! 3. Slab clip, starting from `t_enter = tmin`, `t_exit = tmax`: a parallel axis with
//!    `origin[a] < min[a] || origin[a] > max[a]` misses; otherwise `t0 = (min[a] - origin[a]) *
//!    inv[a]`, `t1 = (max[a] - origin[a]) * inv[a]`, `t_enter = max(t_enter, min(t0, t1))`,
//!    `t_exit = min(t_exit, max(t0, t1))`. If `t_enter > t_exit` the ray visits no cell. (A ray
//!    starting inside the grid thus enters at `tmin`.)
//! 4. Start cell: `p = origin + dir * t_enter`, `cell[a] = int(clamp(floor((p[a] - min[a]) /
//!    cell_size[a]), 0, resolution[a] - 1))`.
//! 5. Per axis: parallel: `step = 0`, `t_delta = t_first = inf`. `dir[a] > 0`: `step = 1`,
//!    `boundary = min[a] + float(cell[a] + 1) * cell_size[a]`. `dir[a] < 0`: `step = -1`,
//!    `boundary = min[a] + float(cell[a]) * cell_size[a]`. Then `t_first = (boundary -
//!    origin[a]) * inv[a]`, `t_delta = cell_size[a] * abs(inv[a])`, `t_max = t_first`, `k = 0`.
//! 6. Visit the cell. Its exit distance is `min(t_max.x, t_max.y, t_max.z)`.
//! 7. Step: the axis with the smallest `t_max` — ties go to x before y before z (`a = x if
//!    t_max.x <= t_max.y && t_max.x <= t_max.z, else y if t_max.y <= t_max.z, else z`). Stop if
//!    `step[a] == 0` or `t_max[a] > tmax`. Else `cell[a] += step[a]`; stop if it left
//!    `0..resolution[a]`; else `k[a] += 1`, `t_max[a] = t_first[a] + k[a] * t_delta[a]`, go to 6.
//!
//! `t_max` is recomputed from the step count instead of accumulated (`t_max += t_delta`) so that
//! its error stays a few ulps however long the walk, within the builder's cell margin
//! ([`Grid::margin`]).

use glam::Vec3;

use super::Grid;

/// A ray segment `origin + t * dir`, `t` in `[tmin, tmax]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point (`t = 0`).
    pub origin: Vec3,
    /// Direction; need not be normalised.
    pub dir: Vec3,
    /// Nearest accepted distance.
    pub tmin: f32,
    /// Farthest accepted distance.
    pub tmax: f32,
}

/// Work done by one traversal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalCounts {
    /// Cells visited, empty ones included.
    pub cells_visited: u32,
    /// Calls of the intersection callback.
    pub primitive_tests: u32,
}

/// Closest hit along `ray`: `(primitive, t)` of the nearest intersection with `t` in
/// `[tmin, tmax]`.
///
/// Cells are visited front to back; every primitive a cell references is tested with
/// `intersect(i, ray)`, which returns the distance of its hit with `ray`, if any, within the
/// `[tmin, tmax]` of the ray it is given (the callback gets `ray` with `tmax` shrunk to the best
/// hit so far). A hit is accepted only if `t <= ` the current cell's exit distance, so a primitive
/// spanning several cells is right without mailboxing: a hit beyond the cell is not accepted
/// there (and does not shrink `tmax`) but is found again in the cell that holds it. Within a cell
/// a later primitive replaces the best only if strictly closer. The walk stops after the first
/// cell with an accepted hit, the first cell whose exit distance lies beyond it.
pub fn closest_hit(
    grid: &Grid,
    ray: &Ray,
    mut intersect: impl FnMut(u32, &Ray) -> Option<f32>,
) -> (Option<(u32, f32)>, TraversalCounts) {
    let mut counts = TraversalCounts::default();
    let Some(mut walk) = CellWalk::start(grid, ray) else {
        return (None, counts);
    };
    let mut best: Option<(u32, f32)> = None;
    let mut shrunk = *ray;
    loop {
        counts.cells_visited += 1;
        let cell_exit = walk.cell_exit();
        for &prim in grid.cell_references(walk.cell_index(grid)) {
            counts.primitive_tests += 1;
            let Some(t) = intersect(prim, &shrunk) else {
                continue;
            };
            let closer = match best {
                Some((_, best_t)) => t < best_t,
                None => t <= ray.tmax,
            };
            if closer && t >= ray.tmin && t <= cell_exit {
                best = Some((prim, t));
                shrunk.tmax = t;
            }
        }
        if best.is_some() || !walk.step(ray.tmax) {
            return (best, counts);
        }
    }
}

/// Any hit along `ray`: whether some referenced primitive has an intersection with `t` in
/// `[tmin, tmax]`; stops at the first one (no cell-exit test is needed to answer yes or no).
/// Cells and callback are as for [`closest_hit`]; the callback always gets `ray` itself.
pub fn any_hit(
    grid: &Grid,
    ray: &Ray,
    mut intersect: impl FnMut(u32, &Ray) -> Option<f32>,
) -> (bool, TraversalCounts) {
    let mut counts = TraversalCounts::default();
    let Some(mut walk) = CellWalk::start(grid, ray) else {
        return (false, counts);
    };
    loop {
        counts.cells_visited += 1;
        for &prim in grid.cell_references(walk.cell_index(grid)) {
            counts.primitive_tests += 1;
            if intersect(prim, ray).is_some_and(|t| t >= ray.tmin && t <= ray.tmax) {
                return (true, counts);
            }
        }
        if !walk.step(ray.tmax) {
            return (false, counts);
        }
    }
}

/// State of the 3D-DDA (steps 2–7 of the module docs).
struct CellWalk {
    cell: [i32; 3],
    resolution: [i32; 3],
    step: [i32; 3],
    t_first: [f32; 3],
    t_delta: [f32; 3],
    steps: [f32; 3],
    t_max: [f32; 3],
}

impl CellWalk {
    /// Steps 1–5: clip `ray` to the grid box and set up the walk, or `None` if it visits no cell.
    fn start(grid: &Grid, ray: &Ray) -> Option<Self> {
        if !(ray.origin.is_finite() && ray.dir.is_finite())
            || ray.tmin.is_nan()
            || ray.tmax.is_nan()
        {
            return None;
        }
        let (origin, dir) = (ray.origin.to_array(), ray.dir.to_array());
        let (min, max, size) = (
            grid.min.to_array(),
            grid.max.to_array(),
            grid.cell_size.to_array(),
        );
        let inv = dir.map(|d| 1.0 / d);
        let parallel = inv.map(|i| !i.is_finite());
        if parallel.iter().all(|&p| p) {
            return None;
        }

        let (mut t_enter, mut t_exit) = (ray.tmin, ray.tmax);
        for a in 0..3 {
            if parallel[a] {
                if origin[a] < min[a] || origin[a] > max[a] {
                    return None;
                }
                continue;
            }
            let t0 = (min[a] - origin[a]) * inv[a];
            let t1 = (max[a] - origin[a]) * inv[a];
            t_enter = t_enter.max(t0.min(t1));
            t_exit = t_exit.min(t0.max(t1));
        }
        if t_enter > t_exit {
            return None;
        }

        let resolution = grid.resolution.map(|n| n as i32);
        let mut walk = CellWalk {
            cell: [0; 3],
            resolution,
            step: [0; 3],
            t_first: [f32::INFINITY; 3],
            t_delta: [f32::INFINITY; 3],
            steps: [0.0; 3],
            t_max: [f32::INFINITY; 3],
        };
        for a in 0..3 {
            let p = origin[a] + dir[a] * t_enter;
            // clamp(), written so that a hand-made grid with no cells cannot panic.
            let c = ((p - min[a]) / size[a])
                .floor()
                .max(0.0)
                .min((resolution[a] - 1) as f32);
            walk.cell[a] = c as i32;
            if parallel[a] {
                continue;
            }
            let (step, next) = if dir[a] > 0.0 {
                (1, walk.cell[a] + 1)
            } else {
                (-1, walk.cell[a])
            };
            let boundary = min[a] + next as f32 * size[a];
            walk.step[a] = step;
            walk.t_first[a] = (boundary - origin[a]) * inv[a];
            walk.t_delta[a] = size[a] * inv[a].abs();
            walk.t_max[a] = walk.t_first[a];
        }
        Some(walk)
    }

    /// Index into `grid.cells` of the current cell.
    fn cell_index(&self, grid: &Grid) -> usize {
        grid.cell_index(self.cell.map(|c| c as u32))
    }

    /// Distance at which the ray leaves the current cell.
    fn cell_exit(&self) -> f32 {
        self.t_max[0].min(self.t_max[1]).min(self.t_max[2])
    }

    /// Step 7: move to the next cell; `false` when the walk is over.
    fn step(&mut self, tmax: f32) -> bool {
        let t = self.t_max;
        let a = if t[0] <= t[1] && t[0] <= t[2] {
            0
        } else if t[1] <= t[2] {
            1
        } else {
            2
        };
        if self.step[a] == 0 || t[a] > tmax {
            return false;
        }
        self.cell[a] += self.step[a];
        if self.cell[a] < 0 || self.cell[a] >= self.resolution[a] {
            return false;
        }
        self.steps[a] += 1.0;
        self.t_max[a] = self.t_first[a] + self.steps[a] * self.t_delta[a];
        true
    }
}
