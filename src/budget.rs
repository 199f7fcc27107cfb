//! The memory budget. Everything whose size the scene decides (lattices, bakes, the global
//! grid, forests' instance lists, frames) is estimated before it is allocated and compared
//! with this budget, so that a value that is merely too large is refused with the key to change
//! and the estimate, instead of the process aborting mid-allocation or swapping for minutes.
//!
//! Default: 80 % of the memory the kernel reports available when the process starts
//! (MemAvailable in /proc/meminfo; 8 GiB where that cannot be read). `FORESTCL_MEMORY_GB`
//! (or the `--memory-gb` option, which sets it) overrides it.

use crate::error::{Error, Result};

pub const ENV: &str = "FORESTCL_MEMORY_GB";

/// Used where the machine's available memory cannot be read.
const FALLBACK_BYTES: u64 = 8 << 30;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    pub bytes: u64,
    /// Whether it was given ($FORESTCL_MEMORY_GB) rather than taken from the machine.
    pub given: bool,
}

/// MemAvailable when first asked (the process's start, in effect): later checks must not
/// shrink because earlier work allocated.
fn available() -> Option<u64> {
    static AT_START: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *AT_START.get_or_init(read_available)
}

/// This process's peak resident memory so far (VmHWM in /proc/self/status), bytes; None where
/// that cannot be read.
pub fn peak_resident() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// "peak resident 1.23 GB" (or "peak resident unknown"), for timing summaries.
pub fn peak_line() -> String {
    match peak_resident() {
        Some(b) => format!("peak resident {}", gb(b as f64)),
        None => "peak resident unknown".into(),
    }
}

fn read_available() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

impl Budget {
    /// $FORESTCL_MEMORY_GB, else 80 % of the available memory.
    pub fn current() -> Result<Self> {
        if let Some(v) = std::env::var_os(ENV).filter(|v| !v.is_empty()) {
            let s = v.to_string_lossy();
            let gb: f64 = s.trim().parse().map_err(|_| {
                Error::invalid(ENV, format!("{s:?}"), "must be a number of gigabytes")
            })?;
            if !(gb.is_finite() && gb > 0.0) {
                return Err(Error::invalid(
                    ENV,
                    gb,
                    "must be a positive number of gigabytes",
                ));
            }
            return Ok(Budget {
                bytes: (gb * 1e9) as u64,
                given: true,
            });
        }
        Ok(Budget {
            bytes: available().map_or(FALLBACK_BYTES, |a| a / 5 * 4),
            given: false,
        })
    }

    /// Refuses `bytes` for `what` (naming the key that sizes it) when over the budget;
    /// `hint` says what to change.
    pub fn check(&self, what: &str, bytes: f64, hint: &str) -> Result<()> {
        if bytes <= self.bytes as f64 {
            return Ok(());
        }
        Err(Error::OverBudget {
            what: what.into(),
            needed: gb(bytes),
            budget: format!(
                "{} memory ({})",
                gb(self.bytes as f64),
                if self.given {
                    format!("${ENV}")
                } else {
                    format!("80 % of what is available; set ${ENV} to change it")
                }
            ),
            hint: if hint.is_empty() {
                String::new()
            } else {
                format!(": {hint}")
            },
        })
    }
}

/// `bytes` for people: "1.2 GB", "340 MB".
pub fn gb(bytes: f64) -> String {
    if bytes >= 1e9 {
        format!("{:.1} GB", bytes / 1e9)
    } else {
        format!("{:.0} MB", (bytes / 1e6).max(1.0))
    }
}

/// Checks `bytes` against the current budget.
pub fn check(what: &str, bytes: f64, hint: &str) -> Result<()> {
    Budget::current()?.check(what, bytes, hint)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn over_budget_names_the_key_and_the_estimate() {
        let b = Budget {
            bytes: 1_000_000_000,
            given: true,
        };
        assert!(b.check("x", 5e8, "").is_ok());
        let e = b
            .check("[bake] size = 1024", 1.71e11, "use a smaller lattice")
            .unwrap_err();
        let t = e.to_string();
        assert!(
            t.contains("[bake] size = 1024") && t.contains("171.0 GB") && t.contains("1.0 GB"),
            "{t}"
        );
        assert!(Budget::current().unwrap().bytes > 0);
    }
}
