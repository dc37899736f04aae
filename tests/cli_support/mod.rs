//! Shared helpers of the end-to-end tests of the `luch` command line (`tests/cli.rs`,
//! `tests/profile_cli.rs`, `tests/trace_cli.rs`): a temporary directory removed on drop, one run
//! of the binary and what it printed, the one-line-error contract (exactly one non-empty line
//! on stderr starting with `error`, exit code 1, no panic), PNG sizes, and the device check.
//!
//! Tests that need a Vulkan device (lavapipe is enough) start with `require_device!()`: when
//! there is none they print a note and pass, unless the environment variable `CI` is `true`,
//! where they fail.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// A directory under the system temp dir, unique to this test crate, process and test, removed
/// on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(test: &str) -> TempDir {
        let path = std::env::temp_dir().join(format!(
            "luch-{}-test-{}-{test}",
            env!("CARGO_CRATE_NAME"),
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).expect("create temp dir");
        TempDir(path)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Writes `text` to `name` inside the directory and returns its path.
    pub fn write(&self, name: &str, text: impl AsRef<[u8]>) -> PathBuf {
        let path = self.join(name);
        std::fs::write(&path, text).expect("write fixture");
        path
    }

    /// A fresh, empty subdirectory `name`, so leftovers can be detected.
    pub fn sub(&self, name: &str) -> PathBuf {
        let dir = self.join(name);
        std::fs::create_dir_all(&dir).expect("create subdirectory");
        dir
    }

    /// The subdirectory `out` for the output image (see [`TempDir::sub`]).
    pub fn out_dir(&self) -> PathBuf {
        self.sub("out")
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// What one run of the binary produced.
#[derive(Debug)]
pub struct Run {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    pub fn describe(&self) -> String {
        format!(
            "exit code {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
            self.code, self.stdout, self.stderr
        )
    }

    pub fn stderr_lines(&self) -> Vec<&str> {
        non_empty_lines(&self.stderr)
    }

    pub fn stdout_lines(&self) -> Vec<&str> {
        non_empty_lines(&self.stdout)
    }

    /// Asserts exit code 0 and no panic.
    pub fn assert_ok(&self) {
        assert!(
            self.code == Some(0) && !self.stderr.contains("panicked"),
            "expected success:\n{}",
            self.describe()
        );
    }
}

fn non_empty_lines(text: &str) -> Vec<&str> {
    text.lines().filter(|l| !l.trim().is_empty()).collect()
}

/// Runs the `luch` binary with `args` and waits for it.
pub fn luch<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    luch_with_env(args, &[])
}

/// Runs the `luch` binary with `args` and the environment variables `env` set, and waits for
/// it.
pub fn luch_with_env<I, S>(args: I, env: &[(&str, &OsStr)]) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let output = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("run the luch binary");
    Run {
        code: output.status.code(),
        stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
    }
}

/// Names of the entries of `dir`, sorted.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("read_dir {}: {e}", dir.display()))
        .map(|e| {
            e.expect("dir entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}

/// Asserts the failure contract and returns the single error line.
pub fn assert_error_line(run: &Run) -> String {
    let ctx = run.describe();
    assert!(
        !run.stderr.contains("panicked"),
        "the program panicked:\n{ctx}"
    );
    assert_eq!(run.code, Some(1), "expected exit code 1:\n{ctx}");
    let lines = run.stderr_lines();
    assert_eq!(
        lines.len(),
        1,
        "expected exactly one non-empty line on stderr:\n{ctx}"
    );
    assert!(
        lines[0].starts_with("error"),
        "the stderr line must start with `error`:\n{ctx}"
    );
    lines[0].to_owned()
}

/// Asserts the failure contract and that the error line contains every one of `needles`;
/// returns the line.
pub fn assert_error_containing(run: &Run, needles: &[&str]) -> String {
    let line = assert_error_line(run);
    for needle in needles {
        assert_contains(&line, needle);
    }
    line
}

pub fn assert_contains(line: &str, needle: &str) {
    assert!(
        line.contains(needle),
        "expected the error to contain {needle:?}, got:\n{line}"
    );
}

/// Width and height of a PNG, read from its signature and IHDR chunk.
pub fn png_size(bytes: &[u8]) -> (u32, u32) {
    png_size_of(bytes, "PNG")
}

/// Width and height of the PNG file at `path`.
pub fn png_file_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    png_size_of(&bytes, &path.display().to_string())
}

fn png_size_of(bytes: &[u8], what: &str) -> (u32, u32) {
    assert!(bytes.len() > 24, "{what} too short: {} bytes", bytes.len());
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "not a PNG signature: {what}"
    );
    assert_eq!(&bytes[12..16], b"IHDR", "first chunk is not IHDR: {what}");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

/// Whether the environment variable `CI` is `true`.
pub fn in_ci() -> bool {
    std::env::var("CI").as_deref() == Ok("true")
}

/// The output of `luch devices` (run once per test crate), or `None` (after a note) when no
/// Vulkan device is usable and this is not CI: usable means exit code 0 and a chosen device
/// (a line starting with `*`). Panics under `CI=true` when there is no device.
pub fn devices_listing() -> Option<&'static str> {
    static LISTING: OnceLock<Result<String, String>> = OnceLock::new();
    let listing = LISTING.get_or_init(|| {
        let run = luch(["devices"]);
        let usable = run.code == Some(0) && run.stdout.lines().any(|l| l.starts_with('*'));
        if usable {
            Ok(run.stdout)
        } else {
            Err(run.describe())
        }
    });
    match listing {
        Ok(text) => Some(text.as_str()),
        Err(why) => {
            if in_ci() {
                panic!("CI=true but no usable Vulkan device (`luch devices`):\n{why}");
            }
            eprintln!("note: no usable Vulkan device, skipping this test (`luch devices`):\n{why}");
            None
        }
    }
}

/// The `luch devices` listing, or returns from the calling test when there is no device (see
/// [`devices_listing`]).
macro_rules! require_device {
    () => {
        match $crate::cli_support::devices_listing() {
            Some(listing) => listing,
            None => return,
        }
    };
}
pub(crate) use require_device;
