//! Steady state by transport sweeps: source iteration on the fixed point of eq. (2).
//!
//! At steady state every moving direction obeys `f_i(r + c_i) = a_i(r) f_i(r) + s_i(r)`, with
//! `a_i = 1 + nu_i Omega_ii` (what a node passes on along i) and the scattering source
//! `s_i = sum_{j != i} nu_j Omega_ij f_j`. A pass computes every source from the current state
//! (and f_0's local fixed point), then carries each direction along its lines in upwind order
//! with the newest f_i: the uncollided transport crosses the whole lattice in one pass, so the
//! number of passes follows the scattering order (leaves absorb 70-95 %), not the lattice size.
//!
//! Convergence: `d_k` is the max change of the sampled density a pass made over the nodes a
//! fragment can sample, relative to the light scattered so far (what a bake stores beside the
//! exact beams; at least 1 % of all the light, [`SCATTERED_FLOOR`]). Source iteration
//! contracts geometrically, so with `q` the larger of the last two ratios `d_k / d_{k-1}` the
//! error left after pass k is about `d_k q / (1 - q)`: the estimate a solve reports as its
//! `residual` and stops on below `sweep_tolerance`. The density is recorded as a pass starts,
//! so the check trails by a pass and the state returned is one pass (about q) better.

pub mod lines;
pub mod opencl;
pub mod reference;
pub(crate) mod signatures;

use std::time::Instant;

use rayon::prelude::*;

use super::problem::Problem;
#[cfg(doc)]
use super::problem::Start;
use super::steady::{
    relative_error, relative_error_in, reuse_or_new, Backend, SteadySolver, SteadyState, TraceRow,
};
use super::stepper::flux_of;
use crate::config::SolverSettings;
use crate::error::{Error, Result};
use crate::lattice::d3q19::{is_axial, Q};
use crate::lattice::oblique::edge_density;
use crate::progress::Progress;

/// A back-end of the sweep: the OpenCL kernels or the plain-Rust reference.
pub trait Sweeper: Send {
    /// One pass: records the sampled density of the state as it is, then sources, f_0's local
    /// fixed point, and every moving direction swept (the downward ones first, then the
    /// ground's reflection, then the rest).
    fn pass(&mut self) -> Result<()>;
    /// How the densities the last two passes recorded differ over the sampled region; the
    /// latest becomes the previous. The first call also records the start state's density.
    fn change(&mut self) -> Result<Change>;
    /// Sampled density `sum_{i >= first} f_i` of the state as it is, compact layout.
    fn density(&mut self, first: usize) -> Result<Vec<f32>>;
    /// The full state, compact SoA.
    fn state(&mut self) -> Result<Vec<f32>>;
    /// The flux vector of the state as it is, compact `[axis][node]` (stepper::flux_of).
    fn flux(&mut self) -> Result<Vec<f32>> {
        let f = self.state()?;
        Ok(flux_of(&f, f.len() / Q))
    }
    /// The start field of the direction [`Start::Uncollided`] keeps, as loaded (compact);
    /// taken, so a second call returns None.
    fn kept_start(&mut self) -> Option<Vec<f32>>;
    /// Starts over on a new problem of the same kind; `false` if this sweeper cannot.
    fn reset(&mut self, problem: &Problem) -> Result<bool>;
    /// Blocks until queued work is done (for timing).
    fn finish(&mut self) -> Result<()> {
        Ok(())
    }
}

/// What [`Sweeper::change`] measures over the sampled region.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Change {
    /// `max |rho - rho_prev|`.
    pub diff: f64,
    /// `max |rho|`.
    pub scale: f64,
    /// `max |rho - rho_start|`: the light scattered so far (the start state holds the beams).
    pub scattered: f64,
}

impl Change {
    /// The change relative to the scattered light, which is what a bake stores beside the
    /// exact beams, but never finer than [`SCATTERED_FLOOR`] of all the light.
    pub fn relative(&self) -> f64 {
        let scale = self.scattered.max(SCATTERED_FLOOR * self.scale);
        if scale > 0.0 {
            self.diff / scale
        } else {
            self.diff
        }
    }
}

/// Where the scattered light is below this share of all the light, errors are judged against
/// this share instead: its own relative error would be float rounding of the beams.
pub const SCATTERED_FLOOR: f64 = 0.01;

pub fn new_sweeper(backend: &Backend, problem: &Problem) -> Result<Box<dyn Sweeper>> {
    if problem.boundary.values().is_none() {
        return Err(Error::invalid(
            "boundary",
            "periodic",
            "transport sweeps need a fixed boundary (lines start on it); use time stepping",
        ));
    }
    Ok(match backend {
        Backend::OpenCl(rt) => Box::new(opencl::ClSweeper::new(rt, problem)?),
        Backend::Reference => Box::new(reference::ReferenceSweeper::new(problem)),
    })
}

/// What a node passes on along an axial and an edge direction, `1 + nu_i Omega_ii`, per node
/// (compact), with the second material mixed in by its share; f64 until the final rounding.
pub fn diagonals(problem: &Problem) -> [Vec<f32>; 2] {
    let (m, n) = (&problem.omega.m, problem.dims.nodes());
    let mix = problem.mixture.as_ref();
    let entry = |k: usize, i: usize| match mix {
        Some(x) => {
            let w = x.share[k] as f64;
            (1.0 - w) * m[i][i] + w * x.omega.m[i][i]
        }
        None => m[i][i],
    };
    let axial = (0..n)
        .into_par_iter()
        .map(|k| (1.0 + problem.nu[k] as f64 * entry(k, 1)) as f32)
        .collect();
    let edge = (0..n)
        .into_par_iter()
        .map(|k| (1.0 + edge_density(problem.nu[k]) as f64 * entry(k, 7)) as f32)
        .collect();
    debug_assert!(is_axial(1) && !is_axial(7));
    [axial, edge]
}

/// Transport sweeps to steady state on a chosen back-end; keeps its sweeper (and device
/// memory) between solves of the same lattice.
pub struct TransportSweep {
    backend: Backend,
    sweeper: Option<Box<dyn Sweeper>>,
}

impl TransportSweep {
    pub fn new(backend: Backend) -> Self {
        TransportSweep {
            backend,
            sweeper: None,
        }
    }
}

impl SteadySolver for TransportSweep {
    fn solve(
        &mut self,
        problem: &Problem,
        settings: &SolverSettings,
        progress: Option<&Progress>,
    ) -> Result<SteadyState> {
        let backend = &self.backend;
        let sweeper = reuse_or_new(
            &mut self.sweeper,
            |s| s.reset(problem),
            || new_sweeper(backend, problem),
        )?;
        run_sweeps(sweeper, problem, settings, progress, None).map(|(s, _)| s)
    }
}

/// Below this relative change per pass, passes that stop contracting are taken to have
/// stalled at float rounding (f32 state: rounding differs from pass to pass and scattering
/// amplifies it to about 1e-6): nothing more can be resolved.
pub const NOISE_FLOOR: f64 = 1e-5;

/// What the changes `d` (newest last) of the passes so far say.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Assessment {
    /// The error left after the last measured change d: the geometric tail `d q / (1 - q)`
    /// with q the larger of the last two contraction ratios (one alone is noisy near
    /// rounding); infinite while the passes do not contract; once stalled, the largest of the
    /// last three changes. The state at hand is one pass further on.
    pub estimate: f64,
    /// The last three changes were below [`NOISE_FLOOR`] and did not contract.
    pub stalled: bool,
}

pub fn assess(d: &[f64]) -> Assessment {
    let none = Assessment {
        estimate: f64::INFINITY,
        stalled: false,
    };
    let Some(&last) = d.last() else {
        return none;
    };
    if last == 0.0 {
        return Assessment {
            estimate: 0.0,
            stalled: false,
        };
    }
    // Two ratios at least: the first pass also moves each beam by its forward self-scattering
    // (the start state is the pure uncollided beam), so the first ratio alone is too small.
    let q = match d.len() {
        0..=2 => None,
        _ => d
            .windows(2)
            .rev()
            .take(2)
            .map(|w| {
                if w[0] > 0.0 {
                    w[1] / w[0]
                } else {
                    f64::INFINITY
                }
            })
            .reduce(f64::max),
    };
    match q {
        // The tail after the last measured change: the error of the state it was measured
        // on. The state at hand is one pass past it, about q times better; that margin is
        // kept, since q still grows while faster modes die out (measured: the q^2 tail
        // underestimated the catalpa's green-band error by up to 2 x).
        Some(q) if q < 1.0 => Assessment {
            estimate: last * q / (1.0 - q),
            stalled: false,
        },
        _ if d.len() >= 3 && d[d.len() - 3..].iter().all(|&v| v <= NOISE_FLOOR) => Assessment {
            estimate: d[d.len() - 3..].iter().copied().fold(0.0, f64::max),
            stalled: true,
        },
        _ => none,
    }
}

/// The estimate as written out (bake headers, reports): before the passes contract (or after
/// one pass) the last relative change, or 1 with none measured.
fn finite_estimate(estimate: f64, changes: &[f64]) -> f64 {
    match estimate.is_finite() {
        true => estimate,
        false => changes.last().copied().unwrap_or(1.0),
    }
}

/// Sweeps until the error estimate holds or the pass cap is hit. With `trace`, records per
/// pass the estimate and the error against `trace` (read-backs for it are not timed).
pub fn run_sweeps(
    sweeper: &mut dyn Sweeper,
    problem: &Problem,
    settings: &SolverSettings,
    progress: Option<&Progress>,
    trace: Option<&[f32]>,
) -> Result<(SteadyState, Vec<TraceRow>)> {
    let first = problem.first_sampled_direction();
    let cap = settings.pass_cap(problem.dims);
    let region = trace.and_then(|_| problem.sampled_region());
    let mut rows = Vec::new();
    let (mut passes, mut elapsed) = (0, 0.0);
    let (mut changes, mut estimate, mut converged) = (Vec::new(), f64::INFINITY, false);
    let mut stalled = false;
    while passes < cap {
        let t = Instant::now();
        sweeper.pass()?;
        passes += 1;
        // The change the previous pass made (the first pass has nothing to compare with).
        let change = sweeper.change()?;
        if passes >= 2 {
            changes.push(change.relative());
            let a = assess(&changes);
            estimate = a.estimate;
            stalled = a.stalled;
        }
        if trace.is_some() {
            sweeper.finish()?;
        }
        elapsed += t.elapsed().as_secs_f64();
        if let Some(reference) = trace {
            let rho = sweeper.density(first)?;
            rows.push(TraceRow {
                step: passes,
                elapsed,
                residual: finite_estimate(estimate, &changes),
                error: Some(relative_error_in(&rho, reference, region.as_deref())),
                error_all: Some(relative_error(&rho, reference)),
            });
        }
        if let Some(bar) = progress {
            bar.set_position(passes as u64);
            bar.set_message(format!("error ~{estimate:.2e}"));
        }
        if estimate.is_nan() {
            break;
        }
        if estimate < settings.sweep_tolerance {
            converged = true;
            break;
        }
        if stalled {
            // Float rounding: more passes cannot reach the tolerance (reported).
            break;
        }
    }
    let t = Instant::now();
    let density = sweeper.density(first)?;
    let moment = match problem.moment {
        true => Some(sweeper.flux()?),
        false => None,
    };
    let start = sweeper.kept_start();
    elapsed += t.elapsed().as_secs_f64();
    let state = SteadyState {
        density,
        moment,
        start,
        steps: passes,
        // Written into bake headers: finite always.
        residual: if passes == 0 {
            0.0
        } else {
            finite_estimate(estimate, &changes)
        },
        converged: converged || cap == 0,
        seconds: elapsed,
    };
    Ok((state, rows))
}

#[cfg(test)]
mod tests {
    use super::assess;

    #[test]
    fn the_estimate_is_the_geometric_tail_of_the_changes() {
        let e = |d: &[f64]| assess(d).estimate;
        assert_eq!(e(&[]), f64::INFINITY);
        assert_eq!(e(&[0.3]), f64::INFINITY);
        assert_eq!(e(&[0.3, 0.0]), 0.0);
        assert_eq!(e(&[0.4, 0.1]), f64::INFINITY, "one ratio is not enough");
        // Changes halving: what is left equals the last change.
        assert!((e(&[0.4, 0.2, 0.1]) - 0.1).abs() < 1e-15);
        // The slower of the last two ratios counts.
        assert!((e(&[0.4, 0.1, 0.05]) - 0.05).abs() < 1e-15);
        assert_eq!(e(&[0.1, 0.2]), f64::INFINITY);
        // Stalled at rounding: the largest recent change is all that can be said.
        let a = assess(&[1e-3, 2e-6, 1e-6, 2e-6]);
        assert!(a.stalled && a.estimate == 2e-6, "{a:?}");
        assert!(!assess(&[1e-3, 2e-4, 1e-4, 2e-4]).stalled);
    }
}
