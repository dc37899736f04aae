//! The grid build, in four passes over the primitives:
//!
//! 1. bounds of every primitive (parallel over contiguous chunks of primitives);
//! 2. overlap: each primitive is tested against every cell of its bounds' cell range, and the
//!    `(cell, primitive)` pairs it overlaps are kept, in primitive order (parallel over chunks);
//! 3. count and exclusive prefix sum over cells;
//! 4. fill: the pairs are scattered chunk by chunk, in primitive order, so references come out
//!    ascending within each cell.
//!
//! Each overlap test runs once (pass 2 keeps its pairs rather than counting, then testing again
//! in pass 4), at the price of 8 transient bytes per reference. Chunks are contiguous and merged
//! in order, so the grid is bit-identical for any thread count.

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use glam::{DVec3, Vec3};

use super::grid::{resolution, Grid, GridStats};
use super::Primitives;

/// Below this many primitives every pass runs on the calling thread: starting threads costs more
/// than it saves (measured on a 2-core machine: two threads break even at ~500 triangles of a
/// random soup and win by ~1.4x at 1000-4000).
const PARALLEL_MIN_PRIMITIVES: usize = 1024;

/// Builds the grid; `density` is positive and finite, `threads >= 1`.
pub(super) fn build(prims: &impl Primitives, density: f64, threads: usize) -> (Grid, GridStats) {
    let start = Instant::now();
    let offered = prims.len();
    // Primitive indices and per-cell counts are u32.
    let usable = offered.min(u32::MAX as usize);
    if usable < offered {
        log::warn!(
            "grid: {} primitives past index u32::MAX are skipped",
            offered - usable
        );
    }
    let threads = if usable < PARALLEL_MIN_PRIMITIVES {
        1
    } else {
        threads
    };

    let bounds = in_chunks(usable, threads, |range| {
        range
            .map(|i| prims.bounds(i).filter(|&(lo, hi)| valid_bounds(lo, hi)))
            .collect::<Vec<_>>()
    })
    .concat();
    let union = bounds
        .iter()
        .flatten()
        .copied()
        .reduce(|(lo, hi), (b_lo, b_hi)| (lo.min(b_lo), hi.max(b_hi)));
    let bounded = bounds.iter().flatten().count();
    let (min, max) = Grid::padded_box(union);
    let bounds_done = Instant::now();

    let mut density = density;
    let (grid, pairs) = loop {
        let resolution = resolution(max - min, bounded, density);
        let grid = Grid {
            min,
            max,
            resolution,
            cell_size: (max - min) / Vec3::from_array(resolution.map(|n| n as f32)),
            cells: Vec::new(),
            references: Vec::new(),
        };
        let layout = Layout::new(&grid);
        let pairs = in_chunks(usable, threads, |range| {
            let first = range.start;
            overlap_pairs(prims, &bounds[range], first, &layout)
        });
        let total: usize = pairs.iter().map(Vec::len).sum();
        if total <= u32::MAX as usize || resolution == [1, 1, 1] {
            break (grid, pairs);
        }
        log::warn!("grid: {total} references overflow u32 at {resolution:?}; coarsening");
        density /= 8.0;
    };
    let overlap_done = Instant::now();
    let grid = fill(grid, &pairs);
    drop(pairs);
    log::debug!(
        "grid passes: bounds {:.3} ms, overlap {:.3} ms, fill {:.3} ms",
        (bounds_done - start).as_secs_f64() * 1e3,
        (overlap_done - bounds_done).as_secs_f64() * 1e3,
        overlap_done.elapsed().as_secs_f64() * 1e3
    );

    let stats = GridStats {
        build_seconds: start.elapsed().as_secs_f64(),
        primitives: offered,
        skipped: offered - bounded,
        references: grid.references.len(),
        empty_cells: grid.cells.iter().filter(|c| c[1] == 0).count(),
        bytes: grid.bytes(),
    };
    log::debug!("grid {:?} built: {stats:?}", grid.resolution);
    (grid, stats)
}

/// Bounds the builder accepts: finite, `lo <= hi` on every axis.
pub(super) fn valid_bounds(lo: Vec3, hi: Vec3) -> bool {
    lo.is_finite() && hi.is_finite() && lo.cmple(hi).all()
}

/// Runs `work` on `threads` contiguous ranges splitting `0..len`, and returns the results in
/// range order. One thread runs inline. The grid and the BVH builders share it.
pub(super) fn in_chunks<T: Send>(
    len: usize,
    threads: usize,
    work: impl Fn(Range<usize>) -> T + Sync,
) -> Vec<T> {
    if threads <= 1 || len == 0 {
        return vec![work(0..len)];
    }
    let chunk = len.div_ceil(threads);
    let ranges: Vec<Range<usize>> = (0..len)
        .step_by(chunk)
        .map(|start| start..(start + chunk).min(len))
        .collect();
    std::thread::scope(|scope| {
        let work = &work;
        let handles: Vec<_> = ranges
            .into_iter()
            .map(|range| scope.spawn(move || work(range)))
            .collect();
        handles
            .into_iter()
            .map(|handle| {
                handle
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    })
}

/// The cell geometry the overlap pass needs.
struct Layout {
    min: DVec3,
    cell_size: DVec3,
    margin: DVec3,
    resolution: [u32; 3],
    /// Per axis, per cell: its low and high boundary less/plus the margin, computed in f64 as
    /// `min + i * cell_size ∓ margin` and rounded outward to f32.
    faces: [Vec<(f32, f32)>; 3],
}

impl Layout {
    fn new(grid: &Grid) -> Self {
        let (min, cell_size) = (grid.min.as_dvec3(), grid.cell_size.as_dvec3());
        let margin = grid.margin().as_dvec3();
        let faces = [0, 1, 2].map(|a| {
            (0..grid.resolution[a])
                .map(|i| {
                    let lo = min[a] + f64::from(i) * cell_size[a];
                    let hi = min[a] + f64::from(i + 1) * cell_size[a];
                    (round_down(lo - margin[a]), round_up(hi + margin[a]))
                })
                .collect()
        });
        Self {
            min,
            cell_size,
            margin,
            resolution: grid.resolution,
            faces,
        }
    }

    /// Inclusive range of cells whose enlarged boxes may meet the box `[lo, hi]`.
    fn cell_range(&self, lo: Vec3, hi: Vec3) -> ([u32; 3], [u32; 3]) {
        let cell = |p: DVec3| {
            let c = ((p - self.min) / self.cell_size).floor();
            [0, 1, 2].map(|a| c[a].clamp(0.0, f64::from(self.resolution[a] - 1)) as u32)
        };
        (
            cell(lo.as_dvec3() - self.margin),
            cell(hi.as_dvec3() + self.margin),
        )
    }

    /// Box of cell `(x, y, z)` enlarged by the margin.
    fn cell_box(&self, [x, y, z]: [u32; 3]) -> (Vec3, Vec3) {
        let [fx, fy, fz] = [(0, x), (1, y), (2, z)].map(|(a, i)| self.faces[a][i as usize]);
        (Vec3::new(fx.0, fy.0, fz.0), Vec3::new(fx.1, fy.1, fz.1))
    }

    fn index(&self, [x, y, z]: [u32; 3]) -> u32 {
        let [nx, ny, _] = self.resolution;
        x + nx * (y + ny * z)
    }
}

/// `x` rounded to an f32 at or below it.
pub(super) fn round_down(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) > x {
        f.next_down()
    } else {
        f
    }
}

/// `x` rounded to an f32 at or above it.
pub(super) fn round_up(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) < x {
        f.next_up()
    } else {
        f
    }
}

/// Pass 2 for the primitives `first..first + bounds.len()`: `(cell, primitive)` for every cell
/// each one overlaps, in primitive order.
fn overlap_pairs(
    prims: &impl Primitives,
    bounds: &[Option<(Vec3, Vec3)>],
    first: usize,
    layout: &Layout,
) -> Vec<[u32; 2]> {
    let mut pairs = Vec::with_capacity(bounds.len() * 2);
    for (offset, bounds) in bounds.iter().enumerate() {
        let Some((lo, hi)) = *bounds else { continue };
        let prim = first + offset;
        // `prim < u32::MAX` by the `usable` cap in `build`.
        let id = prim as u32;
        let (c0, c1) = layout.cell_range(lo, hi);
        let thick_axes = (0..3).filter(|&a| c1[a] > c0[a]).count();
        if thick_axes <= 1 {
            // The range is a single cell or a single row of cells, and a connected primitive
            // that spans its bounds along the row, within one cell across it, meets them all.
            for z in c0[2]..=c1[2] {
                for y in c0[1]..=c1[1] {
                    for x in c0[0]..=c1[0] {
                        pairs.push([layout.index([x, y, z]), id]);
                    }
                }
            }
            continue;
        }
        for z in c0[2]..=c1[2] {
            for y in c0[1]..=c1[1] {
                for x in c0[0]..=c1[0] {
                    let (box_lo, box_hi) = layout.cell_box([x, y, z]);
                    if prims.overlaps(prim, box_lo, box_hi) {
                        pairs.push([layout.index([x, y, z]), id]);
                    }
                }
            }
        }
    }
    pairs
}

/// Passes 3 and 4: counts, exclusive prefix sum, and the ordered scatter of `pairs`.
fn fill(mut grid: Grid, pairs: &[Vec<[u32; 2]>]) -> Grid {
    let cell_count = grid
        .resolution
        .iter()
        .map(|&n| n as usize)
        .product::<usize>();
    let mut counts = vec![0u32; cell_count];
    for &[cell, _] in pairs.iter().flatten() {
        counts[cell as usize] += 1;
    }
    let mut next = 0u32;
    grid.cells = counts
        .iter()
        .map(|&count| {
            let first = next;
            next += count;
            [first, count]
        })
        .collect();
    let mut cursor: Vec<u32> = grid.cells.iter().map(|c| c[0]).collect();
    grid.references = vec![0; next as usize];
    for &[cell, prim] in pairs.iter().flatten() {
        let slot = &mut cursor[cell as usize];
        grid.references[*slot as usize] = prim;
        *slot += 1;
    }
    grid
}

/// The threads beyond the first that are free to build a subtree, for the BVH and kd-tree
/// builders. A large node's second child
/// goes to a free thread where there is one, and the thread is free again when that subtree is
/// built, so a lopsided split leaves no thread idle while large nodes remain (a fixed halving
/// of the threads at each split would).
pub(super) struct Workers {
    idle: AtomicUsize,
}

impl Workers {
    /// The threads beyond the calling one, of `threads` in all (at least one), all free.
    pub(super) fn new(threads: usize) -> Self {
        Workers {
            idle: AtomicUsize::new(threads.saturating_sub(1)),
        }
    }

    /// Takes a free thread, if there is one.
    pub(super) fn take(&self) -> bool {
        self.idle
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |idle| {
                idle.checked_sub(1)
            })
            .is_ok()
    }

    /// Takes up to `wanted` free threads; returns how many it took.
    pub(super) fn take_up_to(&self, wanted: usize) -> usize {
        self.idle
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |idle| {
                (idle > 0 && wanted > 0).then(|| idle - idle.min(wanted))
            })
            .map_or(0, |idle| idle.min(wanted))
    }

    pub(super) fn give_back(&self, count: usize) {
        self.idle.fetch_add(count, Ordering::AcqRel);
    }
}
