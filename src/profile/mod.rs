//! Profiling instruments: the JSON profile of a render (docs/profile-format.md) and its
//! timeline in the Chrome trace-event format, from the frame statistics the renderer records.

mod report;
mod trace;

pub use crate::clock::{now_ns, HostSpan};
pub use report::{device_json, Profile, SceneSummary, PROFILE_VERSION};
pub use trace::trace_events;

use std::path::Path;

/// Writes `value` as pretty-printed JSON to `path`, atomically.
pub fn write_json(path: &Path, value: &serde_json::Value) -> crate::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| crate::Error::Output {
        path: path.to_path_buf(),
        msg: e.to_string(),
    })?;
    crate::output::write_atomically(path, |temp| {
        std::fs::write(temp, text).map_err(|e| e.to_string())
    })
}
