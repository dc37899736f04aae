//! The trace-event file's JSON as types: what `luch render --trace-events` writes, in the
//! order it writes it (docs/profile-format.md, "The timeline"). Every event is one
//! [`TraceEvent`]; the fields an event kind does not use are left out of the JSON.

use serde::{Deserialize, Serialize};

use super::names;
use crate::render::Stage;

/// The whole file, in the JSON object form of the Chrome trace-event format.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trace {
    #[serde(rename = "traceEvents")]
    pub trace_events: Vec<TraceEvent>,
    /// Always `ms`.
    #[serde(rename = "displayTimeUnit")]
    pub display_time_unit: String,
    #[serde(rename = "otherData")]
    pub other_data: TraceInfo,
}

/// Who wrote the trace, and of which device.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceInfo {
    /// `luch VERSION`.
    pub generator: String,
    pub device: String,
}

/// One event: a metadata record, a complete slice or a counter sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceEvent {
    pub name: String,
    /// Slices only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cat: Option<Category>,
    pub ph: Phase,
    pub pid: u32,
    /// All but the process's metadata and counters.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tid: Option<u32>,
    /// Microseconds on the host clock; slices and counters.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ts: Option<f64>,
    /// Microseconds; slices only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dur: Option<f64>,
    /// All but host slices.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub args: Option<EventArgs>,
}

/// An event's `ph`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Names a process or thread, or orders the threads.
    #[serde(rename = "M")]
    Metadata,
    /// A slice with a start and a duration.
    #[serde(rename = "X")]
    Complete,
    /// A counter sample.
    #[serde(rename = "C")]
    Counter,
}

/// A slice's `cat`: the track it is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Category {
    Host,
    Gpu,
}

/// An event's `args`, by the event's kind.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum EventArgs {
    /// `process_name`, `thread_name`.
    TrackName(TrackName),
    /// `thread_sort_index`.
    SortIndex(SortIndex),
    /// A GPU slice.
    Dispatch(DispatchArgs),
    /// A counter sample.
    Counter(CounterArgs),
}

/// The name metadata gives a process or thread.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackName {
    pub name: String,
}

/// A thread's place among the tracks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SortIndex {
    pub sort_index: u32,
}

/// The dispatch a GPU slice is: the same fields as the profile's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DispatchArgs {
    /// Index into the profile's `frames`.
    pub frame: usize,
    #[serde(with = "names::stage")]
    pub stage: Stage,
    pub bounce: u32,
    pub wave: u32,
    pub batch: u32,
    pub items_in: u64,
    pub items_out: u64,
}

/// A queue's size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CounterArgs {
    pub size: u64,
}
