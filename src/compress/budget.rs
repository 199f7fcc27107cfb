//! Which bakes to compress. Off: none; on: all. Auto: none if every bake fits the budget
//! uncompressed, else the largest first, one at a time, until the total fits (or all are).

use std::fmt;

use crate::compress::Codec;
use crate::config::compression::{CompressMode, CompressionDef};
use crate::decision::Decision;
use crate::error::Result;

/// Why bakes are or are not compressed.
#[derive(Clone, Debug, PartialEq)]
pub enum CompressReason {
    /// `[compression] mode = "off"`.
    Off,
    /// `[compression] mode = "on"`.
    On(Codec),
    /// Auto: the bakes (MB) exceed the budget (MB).
    OverBudget {
        mb: f64,
        budget_mb: f64,
        codec: Codec,
    },
    /// Auto: they fit.
    FitsBudget { mb: f64, budget_mb: f64 },
}

impl fmt::Display for CompressReason {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let how =
            |c: &Codec| format!("threshold {}, {:?}", c.threshold, c.precision).to_lowercase();
        match self {
            CompressReason::Off => write!(f, "off: [compression] mode = \"off\""),
            CompressReason::On(c) => write!(f, "on: [compression] mode = \"on\" ({})", how(c)),
            CompressReason::OverBudget { mb, budget_mb, codec } => write!(
                f,
                "auto: {mb:.1} MB of bakes exceed the {budget_mb:.0} MB budget; the largest are compressed until the rest fit ({})",
                how(codec)
            ),
            CompressReason::FitsBudget { mb, budget_mb } => write!(
                f,
                "left out: {mb:.1} MB of bakes fit the {budget_mb:.0} MB budget"
            ),
        }
    }
}

/// Whether bakes of `raw` bytes in all will be compressed, and why (for `scene check`).
pub fn describe(raw: usize, cfg: &CompressionDef) -> Decision<CompressReason> {
    let mb = raw as f64 / (1024.0 * 1024.0);
    let budget_mb = cfg.budget_mb;
    match cfg.mode {
        CompressMode::Off => Decision::new(false, CompressReason::Off),
        CompressMode::On => Decision::new(true, CompressReason::On(cfg.codec())),
        CompressMode::Auto if raw as f64 > budget_mb * 1024.0 * 1024.0 => Decision::new(
            true,
            CompressReason::OverBudget {
                mb,
                budget_mb,
                codec: cfg.codec(),
            },
        ),
        CompressMode::Auto => Decision::new(false, CompressReason::FitsBudget { mb, budget_mb }),
    }
}

/// Per model (given its uncompressed bytes, 0 for no bake), whether to compress it.
/// `compress(k)` compresses model k and returns its compressed bytes.
pub fn choose(
    raw: &[usize],
    mode: CompressMode,
    budget: usize,
    mut compress: impl FnMut(usize) -> Result<usize>,
) -> Result<Vec<bool>> {
    let mut chosen = vec![false; raw.len()];
    let wanted = |k: &usize| raw[*k] > 0;
    match mode {
        CompressMode::Off => {}
        CompressMode::On => {
            for k in (0..raw.len()).filter(wanted) {
                compress(k)?;
                chosen[k] = true;
            }
        }
        CompressMode::Auto => {
            let mut total: usize = raw.iter().sum();
            let mut order: Vec<usize> = (0..raw.len()).filter(wanted).collect();
            order.sort_by_key(|&k| std::cmp::Reverse(raw[k]));
            for k in order {
                if total <= budget {
                    break;
                }
                total = total - raw[k] + compress(k)?;
                chosen[k] = true;
            }
        }
    }
    Ok(chosen)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_compresses_the_largest_until_the_rest_fit() {
        let raw = [100, 400, 0, 250];
        let run = |budget| {
            let mut done = Vec::new();
            let c = choose(&raw, CompressMode::Auto, budget, |k| {
                done.push(k);
                Ok(raw[k] / 10)
            })
            .unwrap();
            (c, done)
        };
        assert_eq!(
            run(1000),
            (vec![false; 4], vec![]),
            "fits: nothing compressed"
        );
        assert_eq!(run(500), (vec![false, true, false, false], vec![1]));
        assert_eq!(run(300), (vec![false, true, false, true], vec![1, 3]));
        let all = run(1);
        assert_eq!(
            all.0,
            [true, true, false, true],
            "never a model without a bake"
        );
        let on = choose(&raw, CompressMode::On, usize::MAX, |k| Ok(raw[k])).unwrap();
        assert_eq!(on, [true, true, false, true]);
        let off = choose(&raw, CompressMode::Off, 0, |_| unreachable!()).unwrap();
        assert_eq!(off, [false; 4]);
    }
}
