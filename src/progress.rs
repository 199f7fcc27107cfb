//! Progress bars for long work, drawn to stderr and hidden when it is not a terminal.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

pub fn bar(len: u64, what: &str) -> ProgressBar {
    bar_on(true, len, what)
}

/// A bar shown only if `show` (rank 0 of an MPI job) and stderr is a terminal.
pub fn bar_on(show: bool, len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if !show || !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
            .expect("progress template")
            .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    bar
}
