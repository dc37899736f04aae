//! The host clock of profiles and timelines: nanoseconds since the first time it was read in
//! the process, so host spans of scene loading, grid building and rendering share one origin.
//! A leaf module: the renderer, the Vulkan layer and the profile all read it, and it reads none
//! of them.

use std::sync::OnceLock;
use std::time::Instant;

static ORIGIN: OnceLock<Instant> = OnceLock::new();

/// Nanoseconds since the process's profiling origin (set by the first call).
pub fn now_ns() -> f64 {
    ORIGIN.get_or_init(Instant::now).elapsed().as_nanos() as f64
}

/// A named piece of host-side work.
#[derive(Clone, Debug, PartialEq)]
pub struct HostSpan {
    pub name: String,
    /// The device whose work it was, by its place among the devices sharing a frame; 0 for
    /// work of the process or of a frame on one device.
    pub device: u32,
    /// [`now_ns`] at its start.
    pub start_ns: f64,
    pub duration_ns: f64,
}

impl HostSpan {
    /// The span from `start_ns` ([`now_ns`]) to now.
    pub fn since(name: impl Into<String>, start_ns: f64) -> HostSpan {
        HostSpan {
            name: name.into(),
            device: 0,
            start_ns,
            duration_ns: now_ns() - start_ns,
        }
    }

    /// Runs `work` and records how long it took under `name`.
    pub fn time<T>(spans: &mut Vec<HostSpan>, name: &str, work: impl FnOnce() -> T) -> T {
        let start_ns = now_ns();
        let result = work();
        spans.push(HostSpan {
            name: name.to_string(),
            device: 0,
            start_ns,
            duration_ns: now_ns() - start_ns,
        });
        result
    }
}
