//! Tests of the profile's and the trace's schemas: the names the renderer's enums are written
//! by, and docs/profile-format.md against the types (every field the types write is
//! documented, and every field a table of the doc lists is one the types write).

use std::collections::BTreeSet;

use ash::vk;
use serde_json::Value;

use super::schema::*;
use super::trace_schema::*;
use crate::render::{Atomics, FilmAtomics, GeometryAccess, Stage};

/// docs/profile-format.md.
pub(crate) const DOC: &str = include_str!("../../docs/profile-format.md");

/// The doc from the heading that starts with `from` up to the next `## ` heading.
pub(crate) fn doc_section(from: &str) -> &'static str {
    let start = DOC
        .find(&format!("\n{from}"))
        .unwrap_or_else(|| panic!("no section {from:?} in docs/profile-format.md"));
    let rest = &DOC[start + 1..];
    let end = rest[3..].find("\n## ").map_or(rest.len(), |i| i + 3);
    &rest[..end]
}

/// Every object key in `value`, at any depth; objects that are maps keyed by data (the
/// stages of a frame, the stage times of a bench run) are left out by their key.
pub(crate) fn json_keys(value: &Value, maps: &[&str], out: &mut BTreeSet<String>) {
    match value {
        Value::Object(fields) => {
            for (key, v) in fields {
                out.insert(key.clone());
                if !maps.contains(&key.as_str()) {
                    json_keys(v, maps, out);
                }
            }
        }
        Value::Array(items) => items.iter().for_each(|v| json_keys(v, maps, out)),
        _ => {}
    }
}

/// The words (runs of letters, digits and `_`) inside backticks in `text`.
fn backticked(text: &str) -> BTreeSet<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .flat_map(|code| code.split(|c: char| !(c.is_alphanumeric() || c == '_')))
        .filter(|w| !w.is_empty())
        .map(String::from)
        .collect()
}

/// The words in backticks in the first column of the section's tables (not header rows).
fn first_column(section: &str) -> BTreeSet<String> {
    let lines: Vec<&str> = section.lines().collect();
    let mut out = BTreeSet::new();
    for (i, line) in lines.iter().enumerate() {
        let is_row = line.starts_with('|') && !line.starts_with("|---");
        let is_header = lines.get(i + 1).is_some_and(|l| l.starts_with("|---"));
        if is_row && !is_header {
            let cell = line.split('|').nth(1).unwrap_or("");
            out.extend(backticked(cell));
        }
    }
    out
}

/// Asserts that every key of `samples` is named in the section and that every field the
/// section's tables list is a key of `samples` or one of `values` (documented values, such as
/// stage names, that head table rows).
pub(crate) fn check_doc_section(heading: &str, samples: &[Value], maps: &[&str], values: &[&str]) {
    let section = doc_section(heading);
    let mut keys = BTreeSet::new();
    for sample in samples {
        json_keys(sample, maps, &mut keys);
    }
    let named = backticked(section);
    let undocumented: Vec<&String> = keys.iter().filter(|k| !named.contains(*k)).collect();
    assert!(
        undocumented.is_empty(),
        "{heading}: fields written but not in docs/profile-format.md: {undocumented:?}"
    );
    let unknown: Vec<String> = first_column(section)
        .into_iter()
        .filter(|w| !keys.contains(w) && !values.contains(&w.as_str()))
        .collect();
    assert!(
        unknown.is_empty(),
        "{heading}: docs/profile-format.md lists fields that are not written: {unknown:?}"
    );
}

/// A profile with one of everything, `Some` wherever a field may be `null`.
fn sample_profile() -> Profile {
    let dispatch = Dispatch {
        device: 0,
        stage: Stage::Shade,
        wave: 0,
        bounce: 0,
        batch: 0,
        gpu_start_ms: Some(0.0),
        gpu_ms: Some(1.0),
        items_in: 1,
        items_out: 1,
        mitems_per_s: Some(1.0),
    };
    let frame = Frame {
        stages: [(Stage::Shade, StageTotal::default())]
            .into_iter()
            .collect(),
        costs: Some(Costs::default()),
        bounces: vec![FrameBounce::default()],
        wave_log: vec![Wave {
            bounces: vec![Counters::default()],
            ..Default::default()
        }],
        dispatches: vec![dispatch],
        host: vec![Span::default()],
        ..Default::default()
    };
    Profile {
        scene: Scene {
            mesh_grids: vec![Grid::default()],
            mesh_accels: vec![Accel::default()],
            buffers: vec![Buffer::default()],
            ..Default::default()
        },
        devices: vec![Default::default()],
        host: vec![Span::default()],
        frames: vec![frame],
        ..Default::default()
    }
}

/// A trace with one event of each kind.
fn sample_trace() -> Trace {
    let event = |ph, cat, tid, args| TraceEvent {
        name: String::new(),
        cat,
        ph,
        pid: 1,
        tid,
        ts: Some(0.0),
        dur: Some(0.0),
        args,
    };
    let dispatch = DispatchArgs {
        frame: 0,
        stage: Stage::Shade,
        bounce: 0,
        wave: 0,
        batch: 0,
        items_in: 0,
        items_out: 0,
    };
    Trace {
        trace_events: vec![
            event(
                Phase::Metadata,
                None,
                None,
                Some(EventArgs::TrackName(TrackName {
                    name: String::new(),
                })),
            ),
            event(
                Phase::Metadata,
                None,
                Some(1),
                Some(EventArgs::SortIndex(SortIndex { sort_index: 0 })),
            ),
            event(
                Phase::Complete,
                Some(Category::Gpu),
                Some(2),
                Some(EventArgs::Dispatch(dispatch)),
            ),
            event(
                Phase::Counter,
                None,
                None,
                Some(EventArgs::Counter(CounterArgs { size: 0 })),
            ),
        ],
        display_time_unit: "ms".into(),
        other_data: TraceInfo::default(),
    }
}

#[test]
fn the_doc_names_every_profile_field_and_no_other() {
    let profile = serde_json::to_value(sample_profile()).expect("serialise");
    let stages: Vec<&str> = Stage::ALL.iter().map(|s| s.name()).collect();
    check_doc_section("## The profile", &[profile], &["stages"], &stages);
}

#[test]
fn the_doc_names_every_trace_field_and_no_other() {
    let trace = serde_json::to_value(sample_trace()).expect("serialise");
    let events = ["process_name", "thread_name", "thread_sort_index"];
    check_doc_section("## The timeline", &[trace], &[], &events);
}

#[test]
fn the_doc_gives_the_version() {
    let top = doc_section("## The profile");
    assert!(
        top.contains(&format!("| `version` | integer | `{PROFILE_VERSION}`")),
        "docs/profile-format.md does not give version {PROFILE_VERSION}"
    );
}

#[test]
fn a_profile_reads_back_as_written() {
    let profile = sample_profile();
    let text = serde_json::to_string_pretty(&profile).expect("serialise");
    let back: Profile = serde_json::from_str(&text).expect("deserialise");
    assert_eq!(back, profile);
    let trace = sample_trace();
    let text = serde_json::to_string(&trace).expect("serialise");
    assert_eq!(serde_json::from_str::<Trace>(&text).ok(), Some(trace));
    // A field the schema does not name is an error, not lost.
    let extra = text.replacen("\"displayTimeUnit\"", "\"extra\":1,\"displayTimeUnit\"", 1);
    assert!(serde_json::from_str::<Trace>(&extra).is_err());
}

#[test]
fn enums_are_written_by_the_renderers_names() {
    let name = |v: Value| v.as_str().map(String::from).unwrap_or_default();
    for stage in Stage::ALL {
        let d = Dispatch {
            stage,
            ..sample_profile().frames[0].dispatches[0].clone()
        };
        let v = serde_json::to_value(&d).expect("serialise");
        assert_eq!(name(v["stage"].clone()), stage.name());
        assert_eq!(serde_json::from_value::<Dispatch>(v).ok(), Some(d));
    }
    let settings = |film, geometry_access, atomics| Settings {
        film,
        geometry_access,
        atomics,
        ..Default::default()
    };
    for (s, want) in [
        (
            settings(
                FilmAtomics::FixedPoint,
                GeometryAccess::Auto,
                Atomics::PerRay,
            ),
            ["FixedPoint", "auto", "ray"],
        ),
        (
            settings(
                FilmAtomics::Float,
                GeometryAccess::Address,
                Atomics::PerWorkgroup,
            ),
            ["Float", "address", "workgroup"],
        ),
    ] {
        let v = serde_json::to_value(&s).expect("serialise");
        let got = ["film", "geometry_access", "atomics"].map(|k| name(v[k].clone()));
        assert_eq!(got, want);
        assert_eq!(serde_json::from_value::<Settings>(v).ok(), Some(s));
    }
    let bad = serde_json::json!({"stage": "bogus"});
    assert!(serde_json::from_value::<Dispatch>(bad).is_err());
    for (t, want) in [
        (vk::PhysicalDeviceType::DISCRETE_GPU, "discrete GPU"),
        (vk::PhysicalDeviceType::INTEGRATED_GPU, "integrated GPU"),
        (vk::PhysicalDeviceType::VIRTUAL_GPU, "virtual GPU"),
        (vk::PhysicalDeviceType::CPU, "CPU"),
        (vk::PhysicalDeviceType::OTHER, "other"),
    ] {
        let v = serde_json::to_value(DeviceType::from(t)).expect("serialise");
        assert_eq!(name(v), want);
    }
}
