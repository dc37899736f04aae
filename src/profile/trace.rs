//! A render's timeline in the Chrome trace-event format (the JSON object form), which Perfetto
//! and chrome://tracing open: a host track with slices for scene load, accel build, upload,
//! recording, submission and readback; a GPU-queue track with one slice per dispatch, named
//! after its stage and bounce; and counter tracks for the ray- and shadow-queue sizes. When
//! several devices share the frames, each has a host track and a GPU-queue track of its own.
//!
//! GPU times come from timestamp queries on the device's clock. They are placed on the host's
//! clock at each frame's `gpu_anchor_ns`: calibrated against a reading of the device clock where
//! VK_EXT_calibrated_timestamps exists, else the host time of the frame's first submission (then
//! GPU slices may start a little before the driver really began: the submission's latency).
//!
//! The file's types are in [`trace_schema`](super::trace_schema).

use super::trace_schema::{
    Category, CounterArgs, DispatchArgs, EventArgs, Phase, SortIndex, Trace, TraceEvent, TraceInfo,
    TrackName,
};
use super::{HostSpan, Profile};
use crate::render::{FrameStats, Stage};

const PID: u32 = 1;
const HOST_TID: u32 = 1;
const GPU_TID: u32 = 2;

/// The track of device `device`'s host work: the process's own for device 0.
fn host_tid(device: u32) -> u32 {
    HOST_TID + 2 * device
}

/// The track of device `device`'s GPU queue.
fn gpu_tid(device: u32) -> u32 {
    GPU_TID + 2 * device
}
/// The counter tracks: the ray queue's size at each `closest_hit`, the shadow queue's at each
/// `shadow_test`.
const RAY_QUEUE: &str = "ray queue";
const SHADOW_QUEUE: &str = "shadow queue";

fn us(ns: f64) -> f64 {
    ns * 1e-3
}

fn host_slice(span: &HostSpan) -> TraceEvent {
    TraceEvent {
        name: span.name.clone(),
        cat: Some(Category::Host),
        ph: Phase::Complete,
        pid: PID,
        tid: Some(host_tid(span.device)),
        ts: Some(us(span.start_ns)),
        dur: Some(us(span.duration_ns)),
        args: None,
    }
}

fn counter(name: &str, ts_ns: f64, size: u64) -> TraceEvent {
    TraceEvent {
        name: name.to_string(),
        cat: None,
        ph: Phase::Counter,
        pid: PID,
        tid: None,
        ts: Some(us(ts_ns)),
        dur: None,
        args: Some(EventArgs::Counter(CounterArgs { size })),
    }
}

fn metadata(name: &str, tid: Option<u32>, args: EventArgs) -> TraceEvent {
    TraceEvent {
        name: name.to_string(),
        cat: None,
        ph: Phase::Metadata,
        pid: PID,
        tid,
        ts: None,
        dur: None,
        args: Some(args),
    }
}

fn frame_events(index: usize, frame: &FrameStats, events: &mut Vec<TraceEvent>) {
    events.extend(frame.host_spans.iter().map(host_slice));
    let Some(anchor) = frame.gpu_anchor_ns else {
        return;
    };
    let mut last_end = anchor;
    for d in &frame.dispatch_log {
        let (Some(start), Some(duration)) = (d.gpu_start_ns, d.gpu_ns) else {
            continue;
        };
        let ts = anchor + start;
        last_end = last_end.max(ts + duration);
        let name = if d.stage.outside_bounces() {
            d.stage.name().to_string()
        } else {
            format!("{} bounce {}", d.stage.name(), d.bounce)
        };
        events.push(TraceEvent {
            name,
            cat: Some(Category::Gpu),
            ph: Phase::Complete,
            pid: PID,
            tid: Some(gpu_tid(d.device)),
            ts: Some(us(ts)),
            dur: Some(us(duration)),
            args: Some(EventArgs::Dispatch(DispatchArgs {
                frame: index,
                stage: d.stage,
                bounce: d.bounce,
                wave: d.wave,
                batch: d.batch,
                items_in: d.items_in,
                items_out: d.items_out,
            })),
        });
        match d.stage {
            Stage::ClosestHit => events.push(counter(RAY_QUEUE, ts, d.items_in)),
            Stage::ShadowTest => events.push(counter(SHADOW_QUEUE, ts, d.items_in)),
            _ => {}
        }
    }
    events.push(counter(RAY_QUEUE, last_end, 0));
    events.push(counter(SHADOW_QUEUE, last_end, 0));
}

/// The profile's runs as a trace-event file.
pub fn trace_events(profile: &Profile) -> Trace {
    let track = |name: String| EventArgs::TrackName(TrackName { name });
    let sort = |sort_index| EventArgs::SortIndex(SortIndex { sort_index });
    let mut events = vec![metadata("process_name", None, track("luch".into()))];
    let names = profile.device_names();
    for (d, name) in (0..).zip(names) {
        let host = match (d, names.len()) {
            (_, 1) => "host".to_string(),
            (0, _) => format!("host (device 0: {name})"),
            _ => format!("host of device {d} ({name})"),
        };
        let gpu = match names.len() {
            1 => format!("GPU queue ({name})"),
            _ => format!("GPU queue of device {d} ({name})"),
        };
        events.extend([
            metadata("thread_name", Some(host_tid(d)), track(host)),
            metadata("thread_name", Some(gpu_tid(d)), track(gpu)),
            metadata("thread_sort_index", Some(host_tid(d)), sort(2 * d)),
            metadata("thread_sort_index", Some(gpu_tid(d)), sort(2 * d + 1)),
        ]);
    }
    events.extend(profile.host_spans().iter().map(host_slice));
    for (i, frame) in profile.frames().iter().enumerate() {
        frame_events(i, frame, &mut events);
    }
    Trace {
        trace_events: events,
        display_time_unit: "ms".to_string(),
        other_data: TraceInfo {
            generator: format!("luch {}", env!("CARGO_PKG_VERSION")),
            device: profile.device_names().join(", "),
        },
    }
}
