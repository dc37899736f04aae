//! The Vulkan layer: a headless compute context and RAII wrappers for what the renderer uses.

mod buffer;
mod commands;
mod context;
mod device_info;
mod instance;
mod pipeline;
mod specialize;
mod timestamps;

pub use buffer::{Buffer, BufferDesc};
pub use commands::{compute_barrier, host_read_barrier, CommandRecorder};
pub use context::{choose_devices, Context, ContextDesc, DeviceSelector, Validation};
pub use device_info::{enumerate_devices, version_string, DeviceInfo};
pub use pipeline::{
    ComputePipeline, DescriptorSets, KernelLayout, Specialization, BUFFER_BINDINGS,
};
pub use specialize::{specialize, Specialized};
pub use timestamps::{read_spans, TimedSpans, TimestampPool};
