//! CPU mirror of the GPU traversal in glsl/common/grid.glsl, in f32, over the packed
//! [`SceneGeometry`](super::geometry::SceneGeometry), counting the cells and tests the AOV kernel
//! variants count.
