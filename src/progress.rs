//! The progress bar of `luch render` on stderr: passes done of all frames, time left and the
//! current frame's rays per second, advanced after each pass. Drawn only on a terminal.

use std::io::IsTerminal as _;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use luch::render::Progress;

/// Passes done over `frames` frames of `passes` passes each.
pub struct PassBar {
    bar: ProgressBar,
    passes: u32,
    frames: u32,
}

impl PassBar {
    /// A bar for `frames` frames of `passes` passes; hidden when `quiet` or when stderr is not a
    /// terminal.
    pub fn new(passes: u32, frames: u32, quiet: bool) -> PassBar {
        let total = u64::from(passes) * u64::from(frames);
        let target = if quiet || !std::io::stderr().is_terminal() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        let bar = ProgressBar::with_draw_target(Some(total), target);
        // The template is a constant; a mistake in it would show on the first run.
        if let Ok(style) = ProgressStyle::with_template(
            "{prefix}{elapsed_precise} [{wide_bar}] {pos}/{len} passes | {msg} | ETA {eta}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        let bar_ref = PassBar {
            bar,
            passes,
            frames,
        };
        bar_ref.show_frame(0);
        bar_ref.bar.set_message("first pass");
        bar_ref
    }

    /// The bar itself (to print lines above it).
    pub fn bar(&self) -> &ProgressBar {
        &self.bar
    }

    /// After pass `progress.passes_done` of frame `frame` (from 0).
    pub fn update(&self, frame: u32, progress: &Progress) {
        self.show_frame(frame);
        let rays = progress.rays + progress.shadow_rays;
        let rate = if progress.seconds > 0.0 {
            rays as f64 / progress.seconds * 1e-6
        } else {
            0.0
        };
        self.bar.set_message(format!("{rate:.2} Mrays/s"));
        self.bar.set_position(
            u64::from(frame) * u64::from(self.passes) + u64::from(progress.passes_done),
        );
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }

    fn show_frame(&self, frame: u32) {
        if self.frames > 1 {
            self.bar
                .set_prefix(format!("frame {}/{} ", frame + 1, self.frames));
        }
    }
}
