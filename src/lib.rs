//! luch (лъч, "ray"): a Whitted ray tracer whose every stage runs as a Vulkan compute kernel.
//!
//! The pipeline is a wavefront: camera rays fill a ray queue; per bounce, closest hit, shading
//! (which fills a shadow queue and the next bounce's queue) and the shadow test run as separate
//! kernels chained by indirect dispatch; a resolve kernel turns the film into 8-bit pixels.

pub mod accel;
pub mod aov;
pub mod bench;
pub mod clock;
pub mod error;
pub mod farm;
pub mod gpu;
pub mod output;
pub mod profile;
pub mod query;
pub mod reference;
pub mod render;
pub mod rng;
pub mod sampling;
pub mod scene;
pub mod shape;
pub mod vk;

pub use error::{Error, Result};
