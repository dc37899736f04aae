//! The uniform grid: its memory layout (the one the GPU reads), its resolution rule and the
//! conservative margin by which the builder enlarges every cell.

use glam::{DVec3, Vec3};

use super::{builder, Primitives, DEFAULT_DENSITY};

/// Most cells a grid may have (2^24: 128 MiB of `[first, count]` pairs).
pub const MAX_CELLS: u32 = 1 << 24;

/// Most cells along one axis, which bounds the length of a traversal.
pub const MAX_CELLS_PER_AXIS: u32 = 4096;

/// Padding of the grid box beyond the primitives' bounds, relative to the scene's scale
/// ([`scene_scale`]), so that no primitive lies on an outer face.
const PAD_RELATIVE: f64 = 1e-5;

/// Floor of the padding, so that a scene that is a single point at the origin still gets a box.
const PAD_MIN: f64 = 1e-30;

/// Cell margin relative to the cell size (see [`Grid::margin`]).
pub const MARGIN_CELL_RELATIVE: f32 = 1e-4;

/// Cell margin relative to the grid's scale (see [`Grid::margin`]): about 84 f32 ulps.
pub const MARGIN_SCALE_RELATIVE: f32 = 1e-5;

/// A uniform grid over primitives.
///
/// Cell `(x, y, z)` is `cells[x + nx * (y + ny * z)]`, a `[first, count]` range of
/// `references`; the references of a cell are primitive indices in ascending order. Cell
/// `(x, y, z)` covers `min + (x, y, z) * cell_size ..= min + (x + 1, y + 1, z + 1) * cell_size`,
/// and references every primitive that meets that box enlarged by [`Grid::margin`].
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Low corner of the grid box: the union of the primitives' bounds, less the padding
    /// `1e-5 * (|extent| + max |coordinate|)` (at least 1e-30) on every axis.
    pub min: Vec3,
    /// High corner of the grid box: the union of the bounds plus the same padding.
    pub max: Vec3,
    /// Cells per axis, each at least 1.
    pub resolution: [u32; 3],
    /// `(max - min) / resolution`.
    pub cell_size: Vec3,
    /// Per cell: `[first, count]` into `references`.
    pub cells: Vec<[u32; 2]>,
    /// Primitive indices, grouped by cell, ascending within a cell.
    pub references: Vec<u32>,
}

/// What a build did and what it cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GridStats {
    /// Wall time of the build.
    pub build_seconds: f64,
    /// Primitives offered (`Primitives::len`).
    pub primitives: usize,
    /// Primitives left out: no bounds, non-finite bounds, or an index past `u32::MAX`.
    pub skipped: usize,
    /// Entries in `references`.
    pub references: usize,
    /// Cells with no reference.
    pub empty_cells: usize,
    /// [`Grid::bytes`].
    pub bytes: usize,
}

impl Grid {
    /// Builds a grid over `prims` with density λ = `density` cells per primitive, on
    /// `available_parallelism` threads.
    ///
    /// Resolution (Cleary & Wyvill 1988): with `N` primitives and grid volume `V`, each axis gets
    /// `extent * cbrt(λ N / V)` cells, rounded and clamped to `1..=MAX_CELLS_PER_AXIS`, for about
    /// `λ N` cells in all and never more than `MAX_CELLS` (see [`resolution`], also for flat
    /// scenes). A density that is not a positive finite number is replaced by
    /// [`DEFAULT_DENSITY`].
    ///
    /// The result is the same, bit for bit, for every thread count.
    pub fn build(prims: &impl Primitives, density: f32) -> (Grid, GridStats) {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self::build_with_threads(prims, density, threads)
    }

    /// [`Grid::build`] on at most `threads` threads (at least one); small scenes build on the
    /// calling thread whatever `threads` says.
    pub fn build_with_threads(
        prims: &impl Primitives,
        density: f32,
        threads: usize,
    ) -> (Grid, GridStats) {
        let density = if density.is_finite() && density > 0.0 {
            density
        } else {
            log::warn!("grid density {density} is not a positive number; using {DEFAULT_DENSITY}");
            DEFAULT_DENSITY
        };
        builder::build(prims, f64::from(density), threads.max(1))
    }

    /// Bytes of the two arrays the GPU reads: `cells` (8 per cell) and `references` (4 each).
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.cells.as_slice())
            + std::mem::size_of_val(self.references.as_slice())
    }

    /// Index into `cells` of cell `(x, y, z)`.
    pub fn cell_index(&self, cell: [u32; 3]) -> usize {
        let [nx, ny, _] = self.resolution.map(|n| n as usize);
        let [x, y, z] = cell.map(|c| c as usize);
        x + nx * (y + ny * z)
    }

    /// Primitives referenced by the cell at `index` (empty past the end).
    pub fn cell_references(&self, index: usize) -> &[u32] {
        self.cells
            .get(index)
            .and_then(|&[first, count]| {
                self.references
                    .get(first as usize..first as usize + count as usize)
            })
            .unwrap_or(&[])
    }

    /// The amount, per axis, by which the builder enlarges every cell box before testing overlap:
    /// `1e-4 * cell_size + 1e-5 * (|max - min| + max |coordinate of min, max|)`.
    ///
    /// The first term covers the builder's own rounding of cell boxes to f32; the second covers
    /// the f32 error of the traversal's boundary distances, which scales with the coordinates
    /// (about 84 ulps of the grid's scale, enough for ray origins up to about ten grid diagonals
    /// away, GPU division included). Thanks to it a primitive that touches a cell face — or
    /// misses it by less than the traversal's rounding — is referenced by the cells on both
    /// sides. It does not cover an intersector's own error in `t`, which at grazing incidence
    /// can be larger.
    pub fn margin(&self) -> Vec3 {
        let scale =
            (self.max - self.min).length() + self.min.abs().max(self.max.abs()).max_element();
        MARGIN_CELL_RELATIVE * self.cell_size + Vec3::splat(MARGIN_SCALE_RELATIVE * scale)
    }

    /// The grid box `(min, max)` of primitives whose bounds' union is `(lo, hi)` (`None`: no
    /// primitive), padded as documented on [`Grid::min`].
    pub(super) fn padded_box(union: Option<(Vec3, Vec3)>) -> (Vec3, Vec3) {
        let (lo, hi) = union.unwrap_or((Vec3::ZERO, Vec3::ZERO));
        let pad = PAD_RELATIVE * scene_scale(lo.as_dvec3(), hi.as_dvec3());
        let pad = Vec3::splat(pad.max(PAD_MIN) as f32);
        let mut min = lo - pad;
        let mut max = hi + pad;
        // Rounding to f32 may swallow a padding below an ulp; then step one ulp outward.
        for a in 0..3 {
            if min[a] >= lo[a] {
                min[a] = lo[a].next_down();
            }
            if max[a] <= hi[a] {
                max[a] = hi[a].next_up();
            }
        }
        (min, max)
    }
}

/// `|hi - lo| + max |coordinate|`: the length against which paddings and margins are relative.
fn scene_scale(lo: DVec3, hi: DVec3) -> f64 {
    (hi - lo).length() + lo.abs().max(hi.abs()).max_element()
}

/// Cells per axis for a grid box of `extent` holding `primitives` primitives at `density`.
///
/// Cleary & Wyvill 1988: axis `a` gets `n_a = extent_a * s` cells with `s = cbrt(T / V)`, where
/// `T = clamp(density * primitives, 1, MAX_CELLS)` is the target cell count and `V` the volume,
/// so that `n_x n_y n_z ≈ T`. Flat and thin scenes: an axis whose `n_a` would be under one cell is
/// given exactly one and left out of the rule, which is then solved over the remaining `k` axes
/// as `s = (T / Π extent)^(1/k)` (a flat square of `N` triangles gets `sqrt(λN)` cells per side;
/// nothing divides by zero). Each count is rounded and clamped to `1..=MAX_CELLS_PER_AXIS`; the
/// total is then about `T` (rounding aside), and the largest count is decreased while the total
/// exceeds `MAX_CELLS`.
pub fn resolution(extent: Vec3, primitives: usize, density: f64) -> [u32; 3] {
    let target = (density * primitives as f64).clamp(1.0, f64::from(MAX_CELLS));
    let extent = extent.as_dvec3().max(DVec3::ZERO).to_array();
    let mut active: Vec<usize> = (0..3).filter(|&a| extent[a] > 0.0).collect();
    let mut scale = 0.0;
    while !active.is_empty() {
        let volume: f64 = active.iter().map(|&a| extent[a]).product();
        scale = (target / volume).powf(1.0 / active.len() as f64);
        let thinnest = active
            .iter()
            .enumerate()
            .min_by(|(_, &a), (_, &b)| extent[a].total_cmp(&extent[b]))
            .map(|(slot, &a)| (slot, a));
        match thinnest {
            Some((slot, a)) if extent[a] * scale < 1.0 => {
                active.remove(slot);
            }
            _ => break,
        }
    }
    let mut res = [1u32; 3];
    for &a in &active {
        let n = (extent[a] * scale).round();
        res[a] = if n.is_finite() {
            n.clamp(1.0, f64::from(MAX_CELLS_PER_AXIS)) as u32
        } else {
            1
        };
    }
    while res.iter().map(|&n| u64::from(n)).product::<u64>() > u64::from(MAX_CELLS) {
        let largest = (0..3).max_by_key(|&a| (res[a], a)).unwrap_or(0);
        if res[largest] == 1 {
            break;
        }
        res[largest] -= 1;
    }
    res
}
