//! `cargo bench`: runs `luch bench` — by default the render suite over scenes/bench with three
//! timed frames per scene — and prints its tables. `LUCH_BENCH_ARGS` replaces the arguments
//! (e.g. `LUCH_BENCH_ARGS="--suite grid --repeat 5"`); the binary's own `--help` lists them.

use std::process::{Command, ExitCode};

fn main() -> ExitCode {
    let args = std::env::var("LUCH_BENCH_ARGS").unwrap_or_else(|_| "--repeat 3".into());
    // `cargo bench` passes `--bench` (and any filter); the suite takes its arguments from the
    // environment instead.
    let status = Command::new(env!("CARGO_BIN_EXE_luch"))
        .arg("bench")
        .args(args.split_whitespace())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .status();
    match status {
        Ok(s) if s.success() => ExitCode::SUCCESS,
        Ok(s) => {
            eprintln!("luch bench failed: {s}");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("luch bench: cannot run {}: {e}", env!("CARGO_BIN_EXE_luch"));
            ExitCode::FAILURE
        }
    }
}
