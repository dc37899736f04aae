//! `--log-format json`: one JSON object per line on stdout for farm monitors, in place of the
//! progress bar and the summary lines. Every object has `event` (`start`, `progress`, `done`
//! or `error`), `time` (seconds since the Unix epoch), `elapsed_s` (since the command
//! started) and `tile` (`"I/N"`, or null without `--tile`); the rest depends on the event
//! (docs/farm.md, "Monitoring with the JSON log lines").

use std::io::Write as _;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use clap::ValueEnum;
use serde_json::{json, Map, Value};

/// How a command reports what it does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum LogFormat {
    /// A progress bar on a terminal, and summary lines.
    #[default]
    Human,
    /// One JSON object per line on stdout.
    Json,
}

/// Writes the JSON events of one command.
pub struct EventLog {
    started: Instant,
    tile: Value,
}

impl EventLog {
    /// The log of a command started at `started`, rendering `tile` ("I/N") if any.
    pub fn new(started: Instant, tile: Option<String>) -> EventLog {
        EventLog {
            started,
            tile: tile.map(Value::String).unwrap_or(Value::Null),
        }
    }

    /// Writes the event `event` with `fields`, as one line. A closed stdout is not an error
    /// (the work goes on and its files are written); any other failure to write is.
    pub fn emit(&self, event: &str, fields: Value) -> anyhow::Result<()> {
        let time = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0);
        let mut object = Map::new();
        object.insert("event".into(), json!(event));
        object.insert("time".into(), json!(time));
        object.insert(
            "elapsed_s".into(),
            json!(self.started.elapsed().as_secs_f64()),
        );
        object.insert("tile".into(), self.tile.clone());
        if let Value::Object(fields) = fields {
            object.extend(fields);
        }
        let line = Value::Object(object).to_string();
        let mut out = std::io::stdout().lock();
        match writeln!(out, "{line}").and_then(|()| out.flush()) {
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                Err(anyhow::Error::new(e).context("writing to stdout"))
            }
            _ => Ok(()),
        }
    }
}
