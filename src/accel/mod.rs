//! Acceleration structures over primitives, built on the CPU: the uniform grid, the BVH (binary,
//! 4-wide and 8-wide), the kd-tree and the octree, any one at each level of the scene's two-level
//! structure ([`AccelChoice`]). The kernels walk them (glsl/common/grid_walk.glsl,
//! bvh_walk.glsl, bvh4_walk.glsl, bvh8_walk.glsl, kdtree_walk.glsl, octree_walk.glsl, behind
//! glsl/common/accel.glsl), and so does the one CPU reference of those walks,
//! `crate::reference::mirror`.
//!
//! The grid follows Cleary & Wyvill, "Analysis of an algorithm for fast ray tracing using uniform
//! space subdivision" (The Visual Computer 4(2), 1988) for its resolution, and Amanatides & Woo,
//! "A Fast Voxel Traversal Algorithm for Ray Tracing" (Eurographics 1987) for its traversal.
//!
//! - [`overlap`]: what a grid can hold ([`Primitives`]) and the exact primitive–box tests
//!   (Akenine-Möller 2001 for triangles, Arvo 1990 for spheres).
//! - [`grid`]: the [`Grid`] layout, its resolution rule and the conservative cell margin.
//! - `builder`: the parallel, deterministic build (bounds, overlap, prefix sum, fill).
//! - [`bvh`]: the binned-SAH BVH, its build and its walk.
//! - [`wide`]: the 4- and 8-wide BVHs with compressed child boxes, collapsed from the binary one.
//! - [`kdtree`]: the SAH kd-tree (Wald & Havran 2006), its build and its walk.
//! - [`octree`]: the adaptive octree and its parametric walk (Revelles et al. 2000).
//! - [`kind`]: which structure each level uses.

pub mod bvh;
pub mod grid;
pub mod kdtree;
pub mod kind;
pub mod octree;
pub mod overlap;
pub mod wide;

mod builder;

#[cfg(test)]
mod tests;

pub use bvh::{Bvh, BvhNode, BvhStats};
pub use grid::{Grid, GridStats, MAX_CELLS, MAX_CELLS_PER_AXIS};
pub use kind::{AccelChoice, AccelKind};
pub use overlap::{Boxes, Primitives, Spheres, Triangles};

/// Default grid density λ: the target number of cells per primitive. Chosen by measurement
/// (`luch bench --sweep grid-density=1,2,3,4,6`, docs/BENCHMARKS.md): λ = 3 is within 7 % of
/// the fastest λ for every ray kind on every mesh measured.
pub const DEFAULT_DENSITY: f32 = 3.0;
