//! Ctrl-C (SIGINT) for `luch render`: the first asks the render to stop after the pass it is
//! tracing, so that the passes done are written; a second ends the process at once with
//! [`EXIT_INTERRUPTED`], after any file being written is complete (no partial output).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::Context as _;

/// The exit code of a run ended by Ctrl-C: 128 + SIGINT, as shells report it.
pub const EXIT_INTERRUPTED: u8 = 130;

/// Whether Ctrl-C was pressed, and what to tell the user when it is.
#[derive(Clone)]
pub struct Interrupt {
    requested: Arc<AtomicBool>,
    /// Shown on the first Ctrl-C (the progress bar's `println`, which shows nothing when the
    /// bar is hidden).
    notice: Arc<Mutex<Option<indicatif::ProgressBar>>>,
}

impl Interrupt {
    /// Installs the process's Ctrl-C handler; once per process.
    pub fn install() -> anyhow::Result<Interrupt> {
        let interrupt = Interrupt {
            requested: Arc::new(AtomicBool::new(false)),
            notice: Arc::new(Mutex::new(None)),
        };
        let handler = interrupt.clone();
        ctrlc::set_handler(move || {
            if handler.requested.swap(true, Ordering::SeqCst) {
                luch::output::abort_process(EXIT_INTERRUPTED.into());
            }
            let notice = handler.notice.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(bar) = notice.as_ref() {
                bar.println("interrupted: stopping after this pass (Ctrl-C again to abort)");
            }
        })
        .context("installing the Ctrl-C handler")?;
        Ok(interrupt)
    }

    /// Whether Ctrl-C has been pressed.
    pub fn requested(&self) -> bool {
        self.requested.load(Ordering::SeqCst)
    }

    /// Shows the first Ctrl-C's notice above `bar`.
    pub fn notify_through(&self, bar: &indicatif::ProgressBar) {
        *self.notice.lock().unwrap_or_else(|e| e.into_inner()) = Some(bar.clone());
    }
}
