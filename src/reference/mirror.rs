//! The f32 layer of the CPU reference (src/reference/mod.rs is the exact f64 one): a mirror of the
//! GPU queries of glsl/common/queries.glsl, in f32, over the packed
//! [`SceneGeometry`], counting the cells and tests the AOV kernel variants count.
//!
//! Every function here is a step-for-step copy of its GLSL namesake (glsl/common/grid_walk.glsl,
//! accel.glsl, queries.glsl, csg.glsl, shapes.glsl and shapes/; the tree walks of bvh_walk.glsl,
//! bvh4_walk.glsl, bvh8_walk.glsl, kdtree_walk.glsl and octree_walk.glsl are
//! `crate::accel::bvh::BvhCandidates`, `crate::accel::wide::WideCandidates`,
//! `crate::accel::kdtree::KdTreeWalk` and `crate::accel::octree::OctreeWalk`): the same f32
//! operations on the same operands in the same order,
//! GLSL's `min`/`max`/`clamp`/`floor` and float-to-int conversion as Mesa's lavapipe runs them,
//! and no fused multiply-add. The walk is the 3D-DDA of Amanatides & Woo 1987, "A Fast Voxel
//! Traversal Algorithm for Ray Tracing" (t at the next boundary accumulated by `t_next +=
//! t_delta`, ties to x, then y, then z), over the two-level structure: planes tested apart, a
//! top level (grid, BVH, 4-wide BVH, kd-tree or octree, as [`SceneGeometry::accels`] says) of analytic
//! objects and mesh instances, and per mesh one of those in object space; the queries run over
//! any of them through
//! one candidate stream (`Candidates`, accel.glsl's). Triangles use the watertight test of Woop, Benthin & Wald 2013, "Watertight
//! Ray/Triangle Intersection" (JCGT 2(1)).
//!
//! So for ordinary rays the answers — and the [`Cost`] counts, which the AOV kernels record per
//! pixel — agree exactly with the GPU: every grid cell or tree node entered is one cell
//! (`COUNT_CELL()`),
//! every intersection call one test (`COUNT_TEST()`); a plane is one test per query, a mesh
//! instance reference is no test itself, but its mesh walk's cells and triangle tests count.
//! A CSG reference is one test, its sweep one more per leaf (and per refill of a blob leaf's
//! next crossing) and one interval per leaf crossing it takes (`COUNT_INTERVAL()`).
//! tests/aov.rs checks that pixel by pixel. Rays with NaN or infinite components are outside
//! what is mirrored (the GPU's results for them are implementation-defined).
//!
//! On lavapipe (Mesa 22.3, LLVM 15) the hits are bit for bit the GPU's too — t and barycentrics
//! of 200 000 random rays and 300 000 camera rays through rotated, non-uniformly scaled mesh
//! instances — once one compiler choice is copied: `dot(row, vec4(d, 0.0))` in `instance_ray`
//! sums its products z first (`math::dot_vector`). Other drivers may order, fuse or round
//! differently; the cell and test counts do not depend on such last-bit differences except for
//! rays that graze a cell boundary or an edge.
//!
//! Moving objects (motion blur) are mirrored at one time by the packed geometry as it stands
//! then, [`SceneGeometry::at_time`]: its instances compose each motion with the object's own
//! transform, which the kernels apply one after the other, so there the hits agree to rounding
//! rather than bit for bit.
//!
//! `math` holds the GLSL built-ins, the sphere's roots and the watertight triangle test;
//! `shapes` the shape units and their dispatch; `blob` the blob's field and crossings
//! (shapes/blob.glsl); `csg` the CSG sweep (csg.glsl); this file the walk (grid_walk.glsl) and
//! the queries (queries.glsl).

use glam::Vec3;

use crate::accel::bvh::walk::{BvhCandidates, CandidateStream};
use crate::accel::bvh::{Segment, WalkCost};
use crate::accel::kdtree::{KdTreeWalk, LeafWalk};
use crate::accel::octree::OctreeWalk;
use crate::accel::wide::{Bvh4Candidates, Bvh4Node, Bvh8Candidates, Bvh8Node};
use crate::accel::AccelKind;
use crate::gpu::{
    GpuGrid, GpuInstance, GpuMesh, OBJECT_BLOB, OBJECT_CSG, OBJECT_MESH, SHADOWS_OPAQUE, T_INFINITY,
};

use crate::render::geometry::SceneGeometry;
use blob::{blob_inside, blob_next};
use csg::{csg_sweep, Sweep};
use math::*;
use shapes::{instance_ray, object_crossings, object_line};

mod blob;
mod csg;
mod math;
mod shapes;

/// The nearest hit of [`scene_closest`], as the closest_hit kernel writes it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClosestHit {
    /// Index into [`SceneGeometry::objects`].
    pub object: u32,
    /// Distance in units of the ray's direction.
    pub t: f32,
    /// Triangle index within a mesh; 0 for other objects.
    pub triangle: u32,
    /// Barycentrics of the triangle's second and third vertices (0 for spheres and planes).
    pub u: f32,
    pub v: f32,
}

/// Work of one query, as the AOV kernels count it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Cost {
    /// Grid cells visited (top-level and mesh grids, empty cells included).
    pub cells: u32,
    /// Primitive intersection tests (planes, spheres, triangles, mesh triangles, CSG leaves and
    /// the refills of a blob leaf's next crossing).
    pub tests: u32,
    /// Leaf crossings taken by CSG sweeps (`COUNT_INTERVAL()`).
    pub intervals: u32,
}

// ---- grid_walk.glsl ----

/// `GridWalk`: the state of a walk through one grid.
struct GridWalk {
    cell: [i32; 3],
    step: [i32; 3],
    t_next: V3,
    t_delta: V3,
    t_entry: f32,
    t_end: f32,
    budget: i32,
}

/// `grid_walk_begin`: clips [tmin, tmax] to the grid's box, finds the first cell.
fn walk_begin(g: &GpuGrid, o: V3, d: V3, tmin: f32, tmax: f32) -> Option<GridWalk> {
    let (mut t0, mut t1) = (tmin, tmax);
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < g.min[a] || o[a] > g.max[a] {
                return None;
            }
        } else {
            let inv = 1.0 / d[a];
            let near = (g.min[a] - o[a]) * inv;
            let far = (g.max[a] - o[a]) * inv;
            t0 = max(t0, min(near, far));
            t1 = min(t1, max(near, far));
        }
    }
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN misses, as in GLSL
    if !(t0 <= t1) {
        return None;
    }
    let res = g.resolution.map(|r| r as i32);
    let mut w = GridWalk {
        cell: [0; 3],
        step: [0; 3],
        t_next: [T_INFINITY; 3],
        t_delta: [T_INFINITY; 3],
        t_entry: t0,
        t_end: t1,
        budget: res[0] + res[1] + res[2] + 3,
    };
    for a in 0..3 {
        let p = o[a] + t0 * d[a];
        let c = to_int(((p - g.min[a]) / g.cell_size[a]).floor());
        w.cell[a] = c.max(0).min(res[a] - 1);
    }
    for a in 0..3 {
        if d[a] > 0.0 {
            w.step[a] = 1;
            w.t_next[a] = (g.min[a] + (w.cell[a] + 1) as f32 * g.cell_size[a] - o[a]) / d[a];
            w.t_delta[a] = g.cell_size[a] / d[a];
        } else if d[a] < 0.0 {
            w.step[a] = -1;
            w.t_next[a] = (g.min[a] + w.cell[a] as f32 * g.cell_size[a] - o[a]) / d[a];
            w.t_delta[a] = -g.cell_size[a] / d[a];
        }
    }
    Some(w)
}

/// `grid_walk_exit`: where the current cell ends along the ray.
fn walk_exit(w: &GridWalk) -> f32 {
    min(min(w.t_next[0], min(w.t_next[1], w.t_next[2])), w.t_end)
}

/// `grid_walk_cell`: index of the current cell in the shared cell array.
fn walk_cell(g: &GpuGrid, w: &GridWalk) -> usize {
    let c = w.cell.map(|c| c as u32);
    let r = g.resolution;
    r[3].wrapping_add(c[0])
        .wrapping_add(r[0].wrapping_mul(c[1].wrapping_add(r[1].wrapping_mul(c[2])))) as usize
}

/// `grid_walk_next`: steps into the next cell (ties to x, then y, then z); false at the end.
fn walk_next(g: &GpuGrid, w: &mut GridWalk) -> bool {
    if walk_exit(w) >= w.t_end {
        return false;
    }
    w.budget -= 1;
    if w.budget <= 0 {
        return false;
    }
    let n = w.t_next;
    let x = n[0] <= n[1] && n[0] <= n[2];
    let y = !x && n[1] <= n[2];
    let a = if x {
        0
    } else if y {
        1
    } else {
        2
    };
    w.cell[a] += w.step[a];
    if (0..3).any(|k| w.cell[k] < 0 || w.cell[k] >= g.resolution[k] as i32) {
        return false;
    }
    w.t_entry = n[a];
    w.t_next[a] = n[a] + w.t_delta[a];
    true
}

/// One uniform grid as the kernels read it: its record and the shared cell and reference
/// arrays it indexes (see `render::geometry`).
#[derive(Clone, Copy, Debug)]
pub struct GridArrays<'a> {
    pub grid: &'a GpuGrid,
    pub cells: &'a [[u32; 2]],
    pub references: &'a [u32],
}

impl<'a> GridArrays<'a> {
    /// The references of the walk's current cell.
    fn cell_refs(&self, w: &GridWalk) -> &'a [u32] {
        let [first, count] = self.cells[walk_cell(self.grid, w)];
        let base = (self.grid.reference_base[0] + first) as usize;
        &self.references[base..base + count as usize]
    }
}

/// The references of the walk's current cell.
fn cell_refs<'a>(geometry: &'a SceneGeometry, g: &'a GpuGrid, w: &GridWalk) -> &'a [u32] {
    GridArrays {
        grid: g,
        cells: &geometry.cells,
        references: &geometry.references,
    }
    .cell_refs(w)
}

/// The closest primitive of one grid along `o + t·d` in [tmin, tmax], walked as the kernels walk
/// a mesh's grid (`mesh_closest`): each primitive a visited cell references is tested by
/// `intersect(primitive, lo, hi)`, which returns its hit if one lies in [lo, hi] — `hi` is the
/// best hit so far or the cell's exit, whichever is nearer, so a later primitive at the same
/// distance replaces an earlier one — and the walk stops after the cell that holds the best hit.
/// With `any_hit`, it returns at the first hit. Also returns the cells and tests it cost.
pub fn grid_closest(
    arrays: GridArrays<'_>,
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    tmax: f32,
    any_hit: bool,
    mut intersect: impl FnMut(u32, f32, f32) -> Option<f32>,
) -> (Option<(u32, f32)>, Cost) {
    let mut cost = Cost::default();
    let Some(mut w) = walk_begin(arrays.grid, o, d, tmin, tmax) else {
        return (None, cost);
    };
    let mut best: Option<(u32, f32)> = None;
    loop {
        cost.cells += 1;
        let cell_exit = walk_exit(&w);
        for &primitive in arrays.cell_refs(&w) {
            cost.tests += 1;
            let limit = min(best.map_or(tmax, |b| b.1), cell_exit);
            if let Some(t) = intersect(primitive, tmin, limit) {
                best = Some((primitive, t));
                if any_hit {
                    return (best, cost);
                }
            }
        }
        if best.is_some_and(|b| b.1 <= cell_exit) || !walk_next(arrays.grid, &mut w) {
            return (best, cost);
        }
    }
}

// ---- accel.glsl ----

/// `grid_candidates_*` of grid_walk.glsl: a grid walk as a stream of the references of the
/// cells it visits.
struct GridCandidates<'a> {
    grid: &'a GpuGrid,
    geometry: &'a SceneGeometry,
    w: GridWalk,
    refs: &'a [u32],
    next: usize,
}

impl GridCandidates<'_> {
    /// `grid_candidates_enter_cell`.
    fn enter_cell(&mut self, cost: &mut Cost) {
        cost.cells += 1;
        self.refs = cell_refs(self.geometry, self.grid, &self.w);
        self.next = 0;
    }
}

/// `KdTreeCandidates` and `OctreeCandidates`: a spatial tree's leaves as a stream of their
/// references (each leaf's range of t is its candidates' range).
struct TreeCandidates<'a, W> {
    walk: W,
    references: &'a [u32],
    next: usize,
    end: usize,
}

impl<'a, W: LeafWalk> TreeCandidates<'a, W> {
    fn new(walk: W, references: &'a [u32]) -> Self {
        TreeCandidates {
            walk,
            references,
            next: 0,
            end: 0,
        }
    }

    /// The next reference, walking on through the leaves as they run out and setting `entry`
    /// and `exit` to each new leaf's range, counting every node entered as a cell.
    fn next(&mut self, cost: &mut Cost, entry: &mut f32, exit: &mut f32) -> Option<u32> {
        while self.next == self.end {
            let mut walk_cost = WalkCost::default();
            let leaf = self.walk.next_leaf(&mut walk_cost);
            cost.cells += walk_cost.nodes;
            let leaf = leaf?;
            (*entry, *exit) = (leaf.entry, leaf.exit);
            self.next = leaf.first as usize;
            self.end = self.next + leaf.count as usize;
        }
        self.next += 1;
        self.references.get(self.next - 1).copied()
    }
}

/// The walk of one kind (`Candidates` of accel.glsl holds one of each; one is used).
enum Walk<'a> {
    Grid(GridCandidates<'a>),
    Bvh(BvhCandidates<'a>),
    Bvh4(Bvh4Candidates<'a>),
    Bvh8(Bvh8Candidates<'a>),
    KdTree(TreeCandidates<'a, KdTreeWalk<'a>>),
    Octree(TreeCandidates<'a, OctreeWalk<'a>>),
}

/// `Candidates`: a walk through one level's structure as a stream of candidate primitives,
/// each with the `[entry, exit)` range of t in which its hits count.
struct Candidates<'a> {
    walk: Walk<'a>,
    entry: f32,
    exit: f32,
}

/// Which structure a walk goes through: the top level, or a mesh's.
#[derive(Clone, Copy)]
enum Level<'a> {
    Top,
    Mesh(&'a GpuMesh),
}

impl<'a> Candidates<'a> {
    /// `candidates_begin`: the walk of `level` over [tmin, tmax] of `o + t·d`, counting the
    /// first cell it enters; `None` when it yields nothing.
    #[allow(clippy::too_many_arguments)]
    fn begin(
        geometry: &'a SceneGeometry,
        level: Level<'a>,
        o: V3,
        d: V3,
        tmin: f32,
        tmax: f32,
        cost: &mut Cost,
    ) -> Option<Self> {
        let (kind, grid, tree) = match level {
            Level::Top => (geometry.accels.top, &geometry.top_grid, &geometry.top_tree),
            Level::Mesh(m) => (geometry.accels.mesh, &m.grid, &m.tree),
        };
        match kind {
            AccelKind::Grid => {
                let w = walk_begin(grid, o, d, tmin, tmax)?;
                let mut c = GridCandidates {
                    grid,
                    geometry,
                    w,
                    refs: &[],
                    next: 0,
                };
                c.enter_cell(cost);
                let (entry, exit) = (c.w.t_entry, walk_exit(&c.w));
                Some(Candidates {
                    walk: Walk::Grid(c),
                    entry,
                    exit,
                })
            }
            AccelKind::Bvh => {
                let walk = BvhCandidates::begin(
                    geometry.bvh_nodes(tree),
                    geometry.tree_references(tree),
                    o,
                    d,
                    tmin,
                    tmax,
                )?;
                Some(Candidates {
                    walk: Walk::Bvh(walk),
                    entry: -T_INFINITY,
                    exit: T_INFINITY,
                })
            }
            AccelKind::Bvh4 => {
                let walk = Bvh4Candidates::begin(
                    geometry.tree_nodes::<Bvh4Node>(tree),
                    geometry.tree_references(tree),
                    (xyz(tree.min), xyz(tree.max)),
                    o,
                    d,
                    tmin,
                    tmax,
                )?;
                Some(Candidates {
                    walk: Walk::Bvh4(walk),
                    entry: -T_INFINITY,
                    exit: T_INFINITY,
                })
            }
            AccelKind::Bvh8 => {
                let walk = Bvh8Candidates::begin(
                    geometry.tree_nodes::<Bvh8Node>(tree),
                    geometry.tree_references(tree),
                    (xyz(tree.min), xyz(tree.max)),
                    o,
                    d,
                    tmin,
                    tmax,
                )?;
                Some(Candidates {
                    walk: Walk::Bvh8(walk),
                    entry: -T_INFINITY,
                    exit: T_INFINITY,
                })
            }
            AccelKind::KdTree | AccelKind::Octree => {
                let segment = Segment {
                    origin: Vec3::from_array(o),
                    dir: Vec3::from_array(d),
                    tmin,
                    tmax,
                };
                let (min, max) = (Vec3::from(xyz(tree.min)), Vec3::from(xyz(tree.max)));
                let references = geometry.tree_references(tree);
                let walk = if kind == AccelKind::KdTree {
                    let walk = KdTreeWalk::begin_in(geometry.tree_nodes(tree), min, max, &segment)?;
                    Walk::KdTree(TreeCandidates::new(walk, references))
                } else {
                    let walk = OctreeWalk::begin_in(geometry.tree_nodes(tree), min, max, &segment)?;
                    Walk::Octree(TreeCandidates::new(walk, references))
                };
                Some(Candidates {
                    walk,
                    entry: -T_INFINITY,
                    exit: T_INFINITY,
                })
            }
        }
    }

    /// `candidates_next`: the next candidate, counting the cells or nodes entered for it.
    fn next(&mut self, cost: &mut Cost) -> Option<u32> {
        match &mut self.walk {
            Walk::Grid(c) => {
                while c.next == c.refs.len() {
                    if !walk_next(c.grid, &mut c.w) {
                        return None;
                    }
                    c.enter_cell(cost);
                    (self.entry, self.exit) = (c.w.t_entry, walk_exit(&c.w));
                }
                c.next += 1;
                Some(c.refs[c.next - 1])
            }
            Walk::Bvh(c) => c.next(&mut cost.cells),
            Walk::Bvh4(c) => c.next(&mut cost.cells),
            Walk::Bvh8(c) => c.next(&mut cost.cells),
            Walk::KdTree(c) => c.next(cost, &mut self.entry, &mut self.exit),
            Walk::Octree(c) => c.next(cost, &mut self.entry, &mut self.exit),
        }
    }

    /// `candidates_limit`: ends the walk at t.
    fn limit(&mut self, t: f32) {
        match &mut self.walk {
            Walk::Grid(c) => c.w.t_end = min(c.w.t_end, t),
            Walk::Bvh(c) => c.set_limit(t),
            Walk::Bvh4(c) => c.set_limit(t),
            Walk::Bvh8(c) => c.set_limit(t),
            Walk::KdTree(c) => c.walk.limit(t),
            Walk::Octree(c) => c.walk.limit(t),
        }
    }
}

// ---- queries.glsl: meshes ----

/// Object-space vertices of triangle `tri` of mesh `m`, and its MTL slot: from the indexed
/// triangle, where the kernels read the same floats from the mesh's vertex triplets
/// (`render::geometry`'s `append_triplets`), so that a triplet built wrong shows as a mismatch.
fn mesh_triangle(geometry: &SceneGeometry, m: &GpuMesh, tri: u32) -> ([V3; 3], u32) {
    let idx = geometry.triangles[(m.triangle_base + tri) as usize];
    let vertex = |i: u32| xyz(geometry.positions[(m.vertex_base + i) as usize]);
    ([vertex(idx[0]), vertex(idx[1]), vertex(idx[2])], idx[3])
}

/// `mesh_closest`: the closest triangle in [tmin, t_best] of an object-space ray, updating
/// `best` = (t_best, triangle, uv), a tie going to the lower triangle; with `any_hit`, returns
/// at the first hit.
#[allow(clippy::too_many_arguments)]
fn mesh_closest(
    geometry: &SceneGeometry,
    m: &GpuMesh,
    o: V3,
    d: V3,
    tmin: f32,
    any_hit: bool,
    best: &mut (f32, u32, [f32; 2]),
    cost: &mut Cost,
) -> bool {
    let Some(mut c) = Candidates::begin(geometry, Level::Mesh(m), o, d, tmin, best.0, cost) else {
        return false;
    };
    let wr = watertight_ray(d);
    let mut found = false;
    while let Some(tri) = c.next(cost) {
        let (v, _) = mesh_triangle(geometry, m, tri);
        cost.tests += 1;
        // The test's range ends at the candidate's exit: a hit beyond it is found again in the
        // grid cell that holds it.
        let (t, uv) = intersect_watertight(&wr, o, v, tmin, min(best.0, c.exit));
        if t >= 0.0 && (!found || t < best.0 || tri < best.1) {
            *best = (t, tri, uv);
            found = true;
            if any_hit {
                return true;
            }
            c.limit(t);
        }
    }
    found
}

/// `instance_hit`: the hit on mesh instance `index` (an object of the top level) over
/// [tmin, tmax] of `o + t·d` as (t, triangle, uv): the closest, or with `any_hit` the first
/// found.
#[allow(clippy::too_many_arguments)]
fn instance_hit(
    geometry: &SceneGeometry,
    index: u32,
    o: V3,
    d: V3,
    (tmin, tmax): (f32, f32),
    any_hit: bool,
    cost: &mut Cost,
) -> Option<(f32, u32, [f32; 2])> {
    let inst = &geometry.instances[geometry.objects[index as usize].instance as usize];
    let (lo, ld) = instance_ray(inst, o, d);
    let mesh = &geometry.meshes[inst.mesh as usize];
    let mut local = (tmax, 0, [0.0; 2]);
    (mesh_closest(geometry, mesh, lo, ld, tmin, any_hit, &mut local, cost) && local.0 > 0.0)
        .then_some(local)
}

/// `instance_closest`: the closest hit on mesh instance `index` over [tmin, tmax], where it
/// beats the best so far (`hit_wins`): it becomes the best, and true.
fn instance_closest(
    geometry: &SceneGeometry,
    index: u32,
    o: V3,
    d: V3,
    range: (f32, f32),
    best: &mut (f32, i64, u32, [f32; 2]),
    cost: &mut Cost,
) -> bool {
    match instance_hit(geometry, index, o, d, range, false, cost) {
        Some((t, tri, uv)) if hit_wins(t, index, tri, best.0, best.1, best.2) => {
            *best = (t, index as i64, tri, uv);
            true
        }
        _ => false,
    }
}

/// `instance_occluded`: whether mesh instance `index` lies on `o + t·d` for t in [tmin, tmax].
fn instance_occluded(
    geometry: &SceneGeometry,
    index: u32,
    o: V3,
    d: V3,
    range: (f32, f32),
    cost: &mut Cost,
) -> bool {
    instance_hit(geometry, index, o, d, range, true, cost).is_some()
}

// ---- queries.glsl: analytic objects ----

/// An object's first crossing: t, the part crossed and a triangle's barycentrics.
type FirstCrossing = (f32, u32, [f32; 2]);

/// `swept_first` and `crossed_first`: the first crossing with lo < t < hi of analytic object
/// `index`, as (t, part, a triangle's barycentrics). A CSG's sweep counts its leaves' tests and
/// crossings into `cost`. Where the scene holds CSGs the kernels sweep a lone blob as a CSG of
/// one leaf, uncounted, which makes the same blob_inside and blob_next calls as here.
#[allow(clippy::too_many_arguments)]
fn object_first(
    geometry: &SceneGeometry,
    index: u32,
    o: V3,
    d: V3,
    wr: &WatertightRay,
    lo: f32,
    hi: f32,
    cost: &mut Cost,
) -> Option<FirstCrossing> {
    let obj = &geometry.objects[index as usize];
    if obj.kind == OBJECT_CSG {
        return csg_sweep(geometry, index, o, d, wr, lo, hi, Sweep::First, cost)
            .map(|(t, part)| (t, part, [0.0; 2]));
    }
    if obj.kind == OBJECT_BLOB {
        let (bo, bd) = object_line(&geometry.instances, obj, o, d);
        let start = [bo[0] + lo * bd[0], bo[1] + lo * bd[1], bo[2] + lo * bd[2]];
        let inside = blob_inside(&geometry.objects, obj, start);
        return blob_next(&geometry.objects, obj, bo, bd, lo, hi, inside).map(|t| (t, 0, [0.0; 2]));
    }
    let x = object_crossings(&geometry.instances, obj, o, d, wr);
    x.first(lo, hi).map(|(t, part)| (t, part, x.uv))
}

/// `object_transmittance`: light through analytic object `index` between t in (lo, hi),
/// counting each crossing in [entry, exit) once.
#[allow(clippy::too_many_arguments)]
fn object_transmittance(
    geometry: &SceneGeometry,
    shadow_mode: u32,
    index: u32,
    o: V3,
    d: V3,
    wr: &WatertightRay,
    (lo, hi): (f32, f32),
    (entry, exit): (f32, f32),
    cost: &mut Cost,
) -> V3 {
    let mut transmit = [1.0f32; 3];
    let obj = &geometry.objects[index as usize];
    if obj.kind == OBJECT_CSG {
        let filter = |material| crossing_filter(geometry, shadow_mode, material);
        let sweep = Sweep::Transmit {
            entry,
            exit,
            filter: &filter,
            transmit: &mut transmit,
        };
        // The crossings past this cell's exit count in a later cell.
        csg_sweep(geometry, index, o, d, wr, lo, min(hi, exit), sweep, cost);
        return transmit;
    }
    if obj.kind == OBJECT_BLOB {
        let (bo, bd) = object_line(&geometry.instances, obj, o, d);
        let f = crossing_filter(geometry, shadow_mode, obj.material);
        let start = [bo[0] + lo * bd[0], bo[1] + lo * bd[1], bo[2] + lo * bd[2]];
        let mut inside = blob_inside(&geometry.objects, obj, start);
        let mut t = lo;
        while let Some(next) = blob_next(&geometry.objects, obj, bo, bd, t, min(hi, exit), inside) {
            t = next;
            inside = !inside;
            if t >= entry && t < exit {
                transmit = mul3(transmit, f);
                if blocked(transmit) {
                    break;
                }
            }
        }
        return transmit;
    }
    let n = object_crossings(&geometry.instances, obj, o, d, wr).count_in(lo, hi, entry, exit);
    if n > 0 {
        filter_power(crossing_filter(geometry, shadow_mode, obj.material), n)
    } else {
        transmit
    }
}

// ---- queries.glsl ----

/// `hit_wins`: whether a hit at `t` on object `index`, primitive `prim`, beats the best so far
/// (`t_best` on object `best`, primitive `primitive`; `best < 0` for none yet): nearer, or as
/// near on a lower object, then a lower primitive.
fn hit_wins(t: f32, index: u32, prim: u32, t_best: f32, best: i64, primitive: u32) -> bool {
    let index = i64::from(index);
    t < t_best
        || (t == t_best && best >= 0 && (index < best || (index == best && prim < primitive)))
}

/// `tie_end`: the open far end of the search for hits that can still win: one ulp past `t_best`
/// once there is a best (a finite, positive hit), `t_best` before.
fn tie_end(t_best: f32, best: i64) -> f32 {
    if best >= 0 {
        f32::from_bits(t_best.to_bits() + 1)
    } else {
        t_best
    }
}

/// `scene_closest`: the nearest hit in (0, tmax) of `origin + t·dir` over the whole scene, as
/// the closest_hit kernel finds it, and what finding it cost.
pub fn scene_closest(
    geometry: &SceneGeometry,
    origin: [f32; 3],
    dir: [f32; 3],
    tmax: f32,
) -> (Option<ClosestHit>, Cost) {
    let (o, d) = (origin, dir);
    let mut cost = Cost::default();
    let mut best: i64 = -1;
    let mut t_best = tmax;
    let mut triangle = 0u32;
    let mut uv_best = [0.0f32; 2];
    let wr = watertight_ray(d);
    for &p in &geometry.planes {
        cost.tests += 1;
        let c = object_crossings(
            &geometry.instances,
            &geometry.objects[p as usize],
            o,
            d,
            &wr,
        );
        if let Some((t, _)) = c.first(0.0, t_best) {
            t_best = t;
            best = p as i64;
        }
    }
    let hit = |best: i64, t: f32, triangle: u32, uv: [f32; 2]| {
        (best >= 0).then_some(ClosestHit {
            object: best as u32,
            t,
            triangle,
            u: uv[0],
            v: uv[1],
        })
    };
    // `scene_has_one_mesh`: its mesh first, over the whole segment, and no walk of a top level
    // that holds nothing else.
    let one_mesh = geometry.one_mesh();
    if let Some(index) = one_mesh {
        let mut found = (t_best, best, triangle, uv_best);
        instance_closest(geometry, index, o, d, (0.0, t_best), &mut found, &mut cost);
        (t_best, best, triangle, uv_best) = found;
        if geometry.top_is_one_mesh() {
            return (hit(best, t_best, triangle, uv_best), cost);
        }
    }
    let Some(mut c) = Candidates::begin(geometry, Level::Top, o, d, 0.0, t_best, &mut cost) else {
        return (hit(best, t_best, triangle, uv_best), cost);
    };
    // The last CSG or blob tested and its first crossing (the kernel's SweptObject).
    let mut swept: Option<(u32, Option<FirstCrossing>)> = None;
    while let Some(index) = c.next(&mut cost) {
        let obj = &geometry.objects[index as usize];
        if obj.kind == OBJECT_CSG || obj.kind == OBJECT_BLOB {
            let first = match swept {
                Some((i, first)) if i == index => first,
                _ => {
                    cost.tests += 1;
                    let end = tie_end(t_best, best);
                    let first = object_first(geometry, index, o, d, &wr, 0.0, end, &mut cost);
                    swept = Some((index, first));
                    first
                }
            };
            // A hit beyond this cell is found again in the cell that holds it.
            let wins = |&(t, part, _): &FirstCrossing| {
                hit_wins(t, index, part, t_best, best, triangle) && t <= c.exit
            };
            if let Some((t, part, _)) = first.filter(wins) {
                (t_best, triangle, uv_best) = (t, part, [0.0; 2]);
                best = index as i64;
                c.limit(t_best);
            }
        } else if obj.kind == OBJECT_MESH {
            // Hits before this cell were searched in the earlier cells, which reference the
            // instance too.
            let range = (max(c.entry, 0.0), min(t_best, c.exit));
            let mut found = (t_best, best, triangle, uv_best);
            if one_mesh.is_none()
                && instance_closest(geometry, index, o, d, range, &mut found, &mut cost)
            {
                (t_best, best, triangle, uv_best) = found;
                c.limit(t_best);
            }
        } else {
            cost.tests += 1;
            // A hit beyond this cell is found again in the cell that holds it.
            let end = tie_end(t_best, best);
            let first = object_first(geometry, index, o, d, &wr, 0.0, end, &mut cost);
            let wins = |&(t, part, _): &FirstCrossing| {
                hit_wins(t, index, part, t_best, best, triangle) && t <= c.exit
            };
            if let Some((t, part, uv)) = first.filter(wins) {
                (t_best, triangle, uv_best) = (t, part, uv);
                best = index as i64;
                c.limit(t_best);
            }
        }
    }
    (hit(best, t_best, triangle, uv_best), cost)
}

/// `scene_occluded`: whether anything lies on `origin + t·dir` for t in (0, tmax), as the
/// any_hit kernel decides it (stopping at the first surface found), and what it cost.
pub fn scene_occluded(
    geometry: &SceneGeometry,
    origin: [f32; 3],
    dir: [f32; 3],
    tmax: f32,
) -> (bool, Cost) {
    let (o, d) = (origin, dir);
    let mut cost = Cost::default();
    let wr = watertight_ray(d);
    for &p in &geometry.planes {
        cost.tests += 1;
        let c = object_crossings(
            &geometry.instances,
            &geometry.objects[p as usize],
            o,
            d,
            &wr,
        );
        if c.first(0.0, tmax).is_some() {
            return (true, cost);
        }
    }
    let one_mesh = geometry.one_mesh();
    if let Some(index) = one_mesh {
        let occluded = instance_occluded(geometry, index, o, d, (0.0, tmax), &mut cost);
        if occluded || geometry.top_is_one_mesh() {
            return (occluded, cost);
        }
    }
    let Some(mut c) = Candidates::begin(geometry, Level::Top, o, d, 0.0, tmax, &mut cost) else {
        return (false, cost);
    };
    // The last CSG or blob tested (each one tested missed: a hit returns).
    let mut swept: Option<u32> = None;
    while let Some(index) = c.next(&mut cost) {
        let obj = &geometry.objects[index as usize];
        let occluded = if obj.kind == OBJECT_CSG || obj.kind == OBJECT_BLOB {
            if swept == Some(index) {
                false
            } else {
                swept = Some(index);
                cost.tests += 1;
                object_first(geometry, index, o, d, &wr, 0.0, tmax, &mut cost).is_some()
            }
        } else if obj.kind == OBJECT_MESH {
            let range = (max(c.entry, 0.0), min(tmax, c.exit));
            one_mesh.is_none() && instance_occluded(geometry, index, o, d, range, &mut cost)
        } else {
            cost.tests += 1;
            object_first(geometry, index, o, d, &wr, 0.0, tmax, &mut cost).is_some()
        };
        if occluded {
            return (true, cost);
        }
    }
    (false, cost)
}

/// `filter_power`: f to the power n (n <= 4), as the kernel multiplies it.
fn filter_power(f: V3, n: u32) -> V3 {
    let f2 = mul3(f, f);
    match n {
        1 => f,
        2 => f2,
        3 => mul3(f2, f),
        _ => mul3(f2, f2),
    }
}

/// `crossing_filter`: 0 for opaque surfaces or opaque shadows, else kt·Ot.
fn crossing_filter(geometry: &SceneGeometry, shadow_mode: u32, material: u32) -> V3 {
    let m = &geometry.materials[material as usize];
    let kt = m.shininess_kr_kt_ior[2];
    if shadow_mode == SHADOWS_OPAQUE || kt <= 0.0 {
        return [0.0; 3];
    }
    xyz(m.transmission_color_specular).map(|c| kt * c)
}

/// `mesh_transmittance`: light through an instance's mesh for t in [t0, t1) (object-space ray).
#[allow(clippy::too_many_arguments)]
fn mesh_transmittance(
    geometry: &SceneGeometry,
    shadow_mode: u32,
    inst: &GpuInstance,
    object_material: u32,
    o: V3,
    d: V3,
    t0: f32,
    t1: f32,
    cost: &mut Cost,
) -> V3 {
    let mut transmit = [1.0; 3];
    let m = &geometry.meshes[inst.mesh as usize];
    let Some(mut c) = Candidates::begin(geometry, Level::Mesh(m), o, d, t0, t1, cost) else {
        return transmit;
    };
    let wr = watertight_ray(d);
    while let Some(tri) = c.next(cost) {
        let (v, slot) = mesh_triangle(geometry, m, tri);
        cost.tests += 1;
        let (t, _) = intersect_watertight(&wr, o, v, max(c.entry, t0), c.exit);
        if t >= 0.0 && t < c.exit && t < t1 {
            // `mesh_material`
            let material = if inst.use_mesh_materials != 0 && m.material_base != u32::MAX {
                m.material_base + slot
            } else {
                object_material
            };
            transmit = mul3(transmit, crossing_filter(geometry, shadow_mode, material));
            if blocked(transmit) {
                return [0.0; 3];
            }
        }
    }
    transmit
}

/// `shadow_transmittance`: the light that passes from `origin` to `origin + to_light` (t in
/// (0, 1)) with shadow mode `shadow_mode` ([`SHADOWS_OPAQUE`] or
/// [`SHADOWS_FILTERED`](crate::gpu::SHADOWS_FILTERED)), as the shadow_test kernel finds it, and
/// what it cost. Filtered, every crossing multiplies the light by its material's kt·Ot.
pub fn shadow_transmittance(
    geometry: &SceneGeometry,
    shadow_mode: u32,
    origin: [f32; 3],
    to_light: [f32; 3],
) -> ([f32; 3], Cost) {
    let (o, d) = (origin, to_light);
    let mut cost = Cost::default();
    let mut transmit = [1.0f32; 3];
    let wr = watertight_ray(d);
    for &p in &geometry.planes {
        let obj = &geometry.objects[p as usize];
        cost.tests += 1;
        let c = object_crossings(&geometry.instances, obj, o, d, &wr);
        let n = c.count_in(0.0, 1.0, -T_INFINITY, T_INFINITY);
        if n > 0 {
            let f = crossing_filter(geometry, shadow_mode, obj.material);
            transmit = mul3(transmit, filter_power(f, n));
        }
    }
    if blocked(transmit) {
        return ([0.0; 3], cost);
    }
    // `instance_transmittance`
    let through_instance = |index: u32, (t0, t1): (f32, f32), cost: &mut Cost| {
        let obj = &geometry.objects[index as usize];
        let inst = &geometry.instances[obj.instance as usize];
        let (lo, ld) = instance_ray(inst, o, d);
        mesh_transmittance(
            geometry,
            shadow_mode,
            inst,
            obj.material,
            lo,
            ld,
            t0,
            t1,
            cost,
        )
    };
    let one_mesh = geometry.one_mesh();
    if let Some(index) = one_mesh {
        transmit = mul3(transmit, through_instance(index, (0.0, 1.0), &mut cost));
        if geometry.top_is_one_mesh() {
            return (transmit, cost);
        }
        if blocked(transmit) {
            return ([0.0; 3], cost);
        }
    }
    let Some(mut c) = Candidates::begin(geometry, Level::Top, o, d, 0.0, 1.0, &mut cost) else {
        return (transmit, cost);
    };
    while let Some(index) = c.next(&mut cost) {
        let obj = &geometry.objects[index as usize];
        if obj.kind == OBJECT_MESH {
            if one_mesh.is_none() {
                let f = through_instance(index, (max(c.entry, 0.0), min(c.exit, 1.0)), &mut cost);
                transmit = mul3(transmit, f);
            }
        } else {
            cost.tests += 1;
            // Each crossing is counted once, in the cell whose [entry, exit) holds it.
            let f = object_transmittance(
                geometry,
                shadow_mode,
                index,
                o,
                d,
                &wr,
                (0.0, 1.0),
                (c.entry, c.exit),
                &mut cost,
            );
            transmit = mul3(transmit, f);
        }
        if blocked(transmit) {
            return ([0.0; 3], cost);
        }
    }
    (transmit, cost)
}

#[cfg(test)]
mod tests;
