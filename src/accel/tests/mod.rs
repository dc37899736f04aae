//! Tests of the grid: overlap tests against an independent clipping oracle, builder properties
//! on random soups and the bunny, the resolution rule, and the traversal against brute force.

mod builder;
mod bvh;
mod kdtree;
mod octree;
mod overlap;
mod resolution;
mod scenes;
mod traversal;
mod wide;
