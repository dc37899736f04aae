//! A render's timeline in the Chrome trace-event format (the JSON object form), which Perfetto
//! and chrome://tracing open: a host track with slices for scene load, grid build, upload,
//! recording, submission and readback; a GPU-queue track with one slice per dispatch, named
//! after its stage and bounce; and counter tracks for the ray- and shadow-queue sizes.
//!
//! GPU times come from timestamp queries on the device's clock. They are placed on the host's
//! clock at each frame's `gpu_anchor_ns`: calibrated against a reading of the device clock where
//! VK_EXT_calibrated_timestamps exists, else the host time of the frame's first submission (then
//! GPU slices may start a little before the driver really began: the submission's latency).

use serde_json::{json, Value};

use super::{HostSpan, Profile};
use crate::render::{FrameStats, Stage};

const PID: u32 = 1;
const HOST_TID: u32 = 1;
const GPU_TID: u32 = 2;

fn us(ns: f64) -> f64 {
    ns * 1e-3
}

fn host_slice(span: &HostSpan) -> Value {
    json!({
        "name": span.name,
        "cat": "host",
        "ph": "X",
        "pid": PID,
        "tid": HOST_TID,
        "ts": us(span.start_ns),
        "dur": us(span.duration_ns),
    })
}

fn counter(name: &str, ts_ns: f64, value: u64) -> Value {
    json!({
        "name": name,
        "ph": "C",
        "pid": PID,
        "ts": us(ts_ns),
        "args": { "size": value },
    })
}

fn frame_events(index: usize, frame: &FrameStats, events: &mut Vec<Value>) {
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
        let name = match d.stage {
            Stage::CameraRays | Stage::ResolveFilm => d.stage.name().to_string(),
            _ => format!("{} bounce {}", d.stage.name(), d.bounce),
        };
        events.push(json!({
            "name": name,
            "cat": "gpu",
            "ph": "X",
            "pid": PID,
            "tid": GPU_TID,
            "ts": us(ts),
            "dur": us(duration),
            "args": {
                "frame": index,
                "stage": d.stage.name(),
                "bounce": d.bounce,
                "wave": d.wave,
                "batch": d.batch,
                "items_in": d.items_in,
                "items_out": d.items_out,
            },
        }));
        match d.stage {
            Stage::ClosestHit => events.push(counter("ray queue", ts, d.items_in)),
            Stage::ShadowTest => events.push(counter("shadow queue", ts, d.items_in)),
            _ => {}
        }
    }
    events.push(counter("ray queue", last_end, 0));
    events.push(counter("shadow queue", last_end, 0));
}

/// The profile's runs as a trace-event JSON object.
pub fn trace_events(profile: &Profile) -> Value {
    let mut events = vec![
        json!({"name": "process_name", "ph": "M", "pid": PID, "args": {"name": "luch"}}),
        json!({"name": "thread_name", "ph": "M", "pid": PID, "tid": HOST_TID,
               "args": {"name": "host"}}),
        json!({"name": "thread_name", "ph": "M", "pid": PID, "tid": GPU_TID,
               "args": {"name": format!("GPU queue ({})", profile.device_name())}}),
        json!({"name": "thread_sort_index", "ph": "M", "pid": PID, "tid": HOST_TID,
               "args": {"sort_index": 0}}),
        json!({"name": "thread_sort_index", "ph": "M", "pid": PID, "tid": GPU_TID,
               "args": {"sort_index": 1}}),
    ];
    events.extend(profile.host_spans().iter().map(host_slice));
    for (i, frame) in profile.frames().iter().enumerate() {
        frame_events(i, frame, &mut events);
    }
    json!({
        "traceEvents": events,
        "displayTimeUnit": "ms",
        "otherData": {
            "generator": format!("luch {}", env!("CARGO_PKG_VERSION")),
            "device": profile.device_name(),
        },
    })
}
