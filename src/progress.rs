//! Progress of long work on stderr: a bar on a terminal; plain lines when stderr goes to a log
//! (Slurm, a file), at most one per tenth of the work or per 30 s, so that a long bake is
//! never silent and a log is never flooded; nothing for ranks other than 0.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Longest silence in a log while work goes on.
const LOG_EVERY: Duration = Duration::from_secs(30);

struct LogState {
    start: Instant,
    last: Instant,
    /// The tenth of the work last reported.
    tenth: u64,
    message: String,
}

pub struct Progress {
    bar: ProgressBar,
    what: String,
    /// Some when the lines go to a log.
    log: Option<Mutex<LogState>>,
}

pub fn bar(len: u64, what: &str) -> Progress {
    bar_on(true, len, what)
}

/// Progress shown only if `show` (rank 0 of an MPI job): a bar on a terminal, else lines.
pub fn bar_on(show: bool, len: u64, what: &str) -> Progress {
    let terminal = std::io::stderr().is_terminal();
    let bar = ProgressBar::new(len);
    if !show || !terminal {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
            .expect("progress template")
            .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    let now = Instant::now();
    Progress {
        bar,
        what: what.into(),
        log: (show && !terminal).then(|| {
            Mutex::new(LogState {
                start: now,
                last: now,
                tenth: 0,
                message: String::new(),
            })
        }),
    }
}

impl Progress {
    pub fn set_length(&self, len: u64) {
        if self.bar.length() != Some(len) {
            self.bar.set_length(len);
            if let Some(l) = &self.log {
                l.lock().unwrap().tenth = 0;
            }
        }
    }

    pub fn set_position(&self, pos: u64) {
        self.bar.set_position(pos);
        self.log_line();
    }

    pub fn inc(&self, by: u64) {
        self.bar.inc(by);
        self.log_line();
    }

    pub fn set_message(&self, msg: String) {
        if let Some(l) = &self.log {
            l.lock().unwrap().message = msg.clone();
        }
        self.bar.set_message(msg);
    }

    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
    }

    /// A line beside the bar (on a terminal), or in the log.
    pub fn println(&self, line: String) {
        if self.bar.is_hidden() {
            eprintln!("{line}");
        } else {
            self.bar.println(line);
        }
    }

    /// Runs `f` with the bar hidden (for printing beside it).
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.bar.suspend(f)
    }

    fn log_line(&self) {
        let Some(l) = &self.log else { return };
        let mut s = l.lock().unwrap();
        let (pos, len) = (self.bar.position(), self.bar.length().unwrap_or(0));
        let tenth = (10 * pos).checked_div(len).unwrap_or(0);
        let now = Instant::now();
        if tenth > s.tenth || now - s.last >= LOG_EVERY {
            s.tenth = tenth;
            s.last = now;
            let pct = if len > 0 {
                format!(" ({:.0} %)", 100.0 * pos as f64 / len as f64)
            } else {
                String::new()
            };
            let msg = if s.message.is_empty() {
                String::new()
            } else {
                format!(", {}", s.message)
            };
            eprintln!(
                "{}: {pos}/{len}{pct}{msg}, {:.1} s",
                self.what,
                (now - s.start).as_secs_f64()
            );
        }
    }
}
