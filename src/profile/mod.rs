//! Profiling instruments: the JSON profile of a render (docs/profile-format.md) and its
//! timeline in the Chrome trace-event format, from the frame statistics the renderer records.
//! Both files are written from the types of [`schema`] and [`trace_schema`], which a reader
//! can deserialise them into.

pub(crate) mod names;
mod report;
pub mod schema;
#[cfg(test)]
pub(crate) mod tests;
mod trace;
pub mod trace_schema;

pub use crate::clock::{now_ns, HostSpan};
pub use report::{Profile, SceneSummary};
pub use schema::PROFILE_VERSION;
pub use trace::trace_events;

use std::path::Path;

use serde::Serialize;

/// Writes `value` as pretty-printed JSON to `path`, atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> crate::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| crate::Error::Output {
        path: path.to_path_buf(),
        msg: e.to_string(),
    })?;
    crate::output::write_atomically(path, |temp| {
        std::fs::write(temp, text).map_err(|e| e.to_string())
    })
}
