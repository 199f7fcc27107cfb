//! Steady state by time stepping: a [`SteadySolver`] over any [`Stepper`] back-end.
//!
//! Convergence is judged on the sampled field rho (the density a bake stores), over the nodes a
//! fragment can sample ([`Problem::sampled_region`]): the residual is
//! `max |rho(t) - rho(t - K)| / (K max |rho(t)|)`, the relative change per step over the last
//! check interval K. The solve stops when it falls below the tolerance, or at the step cap,
//! which is reported as not converged.

use std::sync::Arc;
use std::time::Instant;

use crate::progress::Progress;

use super::inplace::InPlaceStepper;
use super::opencl::ClStepper;
use super::problem::Problem;
use super::reference::ReferenceStepper;
use super::stepper::Stepper;
use crate::cl::Runtime;
use crate::config::SolverSettings;
use crate::error::Result;
use crate::lattice::grid::Boundary;

/// Result of one steady solve.
#[derive(Clone, Debug)]
pub struct SteadyState {
    /// Sampled density per node, compact layout.
    pub density: Vec<f32>,
    /// The flux vector `sum_i f_i c_i`, `[axis][node]`, when the problem asked for it.
    pub moment: Option<Vec<f32>>,
    /// The start field of the direction [`crate::solve::Start::Uncollided`] keeps, from
    /// solvers that build the start themselves (the OpenCL sweep, on the device): the beam a
    /// bake subtracts, exactly as the solve started from it.
    pub start: Option<Vec<f32>>,
    pub steps: usize,
    pub residual: f64,
    pub converged: bool,
    /// Seconds spent stepping and checking.
    pub seconds: f64,
}

/// One row of an error-against-run-time trace.
#[derive(Clone, Copy, Debug)]
pub struct TraceRow {
    pub step: usize,
    /// Seconds of stepping so far (read-backs for the trace itself excluded).
    pub elapsed: f64,
    pub residual: f64,
    /// `max |rho - rho_ref| / max |rho_ref|` against a converged run, if one was given, over
    /// the sampled region (where the residual is judged).
    pub error: Option<f64>,
    /// The same over the whole lattice.
    pub error_all: Option<f64>,
}

/// Anything that turns a problem into its steady state. Time stepping is one implementation;
/// a transport-sweep solver is meant to be another.
pub trait SteadySolver {
    fn solve(
        &mut self,
        problem: &Problem,
        settings: &SolverSettings,
        progress: Option<&Progress>,
    ) -> Result<SteadyState>;

    /// Several problems, their steady states in order; solvers that can step small lattices
    /// together override it (time stepping on OpenCL: [`crate::solve::batch`]).
    fn solve_batch(
        &mut self,
        problems: &[Problem],
        settings: &SolverSettings,
    ) -> Result<Vec<SteadyState>> {
        solve_each(self, problems, settings)
    }
}

/// `problems` solved one after another (what a solver without batches does).
pub fn solve_each<S: SteadySolver + ?Sized>(
    solver: &mut S,
    problems: &[Problem],
    settings: &SolverSettings,
) -> Result<Vec<SteadyState>> {
    problems
        .iter()
        .map(|p| solver.solve(p, settings, None))
        .collect()
}

/// Which stepper runs the update.
#[derive(Clone)]
pub enum Backend {
    /// The OpenCL kernels, on the runtime the command created.
    OpenCl(Arc<Runtime>),
    /// The plain-Rust reference (slow; for checking).
    Reference,
}

impl std::fmt::Debug for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Backend::OpenCl(rt) => write!(f, "OpenCl({})", rt.info.name),
            Backend::Reference => f.write_str("Reference"),
        }
    }
}

/// The OpenCL back-end updates fixed-boundary lattices in place (one buffer, no write-allocate
/// traffic) and periodic ones by push into a second buffer.
pub fn new_stepper(backend: &Backend, problem: &Problem) -> Result<Box<dyn Stepper>> {
    Ok(match (backend, problem.boundary) {
        (Backend::OpenCl(rt), Boundary::Periodic) => Box::new(ClStepper::new(rt, problem)?),
        (Backend::OpenCl(rt), _) => Box::new(InPlaceStepper::new(rt, problem)?),
        (Backend::Reference, _) => Box::new(ReferenceStepper::new(problem)),
    })
}

/// The back-end in `slot` reset for a new problem, or where it cannot take it a new one (the
/// old one, and its device memory, freed first).
pub(crate) fn reuse_or_new<T: ?Sized>(
    slot: &mut Option<Box<T>>,
    reset: impl FnOnce(&mut T) -> Result<bool>,
    make: impl FnOnce() -> Result<Box<T>>,
) -> Result<&mut T> {
    let reused = match slot.as_deref_mut() {
        Some(s) => reset(s)?,
        None => false,
    };
    if !reused {
        *slot = None;
        *slot = Some(make()?);
    }
    Ok(slot.as_deref_mut().expect("set above"))
}

pub(crate) fn residual(new: &[f32], old: &[f32], interval: usize, region: Option<&[bool]>) -> f64 {
    let (diff, scale) = max_diff_and_scale(new, old, region);
    if scale == 0.0 {
        return 0.0;
    }
    diff / (interval.max(1) as f64 * scale)
}

/// `(max |a - b|, max |b|)` over the nodes of `region` (all if None), in parallel: this runs
/// on every convergence check.
pub(crate) fn max_diff_and_scale(a: &[f32], b: &[f32], region: Option<&[bool]>) -> (f64, f64) {
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 16;
    let (d, s) = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .enumerate()
        .map(|(c, (a, b))| {
            let inside = |k: usize| region.map(|m| m[c * CHUNK + k]).unwrap_or(true);
            a.iter()
                .zip(b)
                .enumerate()
                .filter(|(k, _)| inside(*k))
                .fold((0.0f32, 0.0f32), |(d, s), (_, (x, y))| {
                    (d.max((x - y).abs()), s.max(y.abs()))
                })
        })
        .reduce(|| (0.0, 0.0), |p, q| (p.0.max(q.0), p.1.max(q.1)));
    (d as f64, s as f64)
}

/// Relative max-norm error of `rho` against `reference`.
pub fn relative_error(rho: &[f32], reference: &[f32]) -> f64 {
    relative_error_in(rho, reference, None)
}

/// Relative max-norm error over the nodes of `region` (all if None).
pub fn relative_error_in(rho: &[f32], reference: &[f32], region: Option<&[bool]>) -> f64 {
    let (diff, scale) = max_diff_and_scale(rho, reference, region);
    if scale == 0.0 {
        diff
    } else {
        diff / scale
    }
}

/// Steps `stepper` until the residual criterion holds or the cap is hit. With `trace`, checks
/// every step and records residual (and error against `trace`'s reference) per step.
pub fn run_to_steady(
    stepper: &mut dyn Stepper,
    problem: &Problem,
    settings: &SolverSettings,
    progress: Option<&Progress>,
    trace: Option<&[f32]>,
) -> Result<(SteadyState, Vec<TraceRow>)> {
    let first = problem.first_sampled_direction();
    let cap = settings.step_cap(problem.dims);
    let interval = if trace.is_some() {
        1
    } else {
        settings.check_every.max(1)
    };
    let mut rows = Vec::new();
    let region = problem.sampled_region();
    let arrival = problem.arrival_steps(region.as_deref());
    // (step whose state was sampled, its density)
    let mut prev = (0, stepper.density(first)?);
    let mut res = f64::INFINITY;
    let mut elapsed = 0.0;
    let mut converged = false;
    while stepper.steps_taken() < cap {
        let k = interval.min(cap - stepper.steps_taken());
        let t = Instant::now();
        let sample = if trace.is_some() {
            stepper.step(k)?;
            stepper.finish()?;
            elapsed += t.elapsed().as_secs_f64();
            (stepper.steps_taken(), stepper.density(first)?)
        } else {
            // Sampled in the last step's pass, one step behind: no extra pass per check.
            let rho = stepper.step_and_sample(k, first)?;
            elapsed += t.elapsed().as_secs_f64();
            (stepper.steps_taken() - 1, rho)
        };
        res = residual(&sample.1, &prev.1, sample.0 - prev.0, region.as_deref());
        if let Some(reference) = trace {
            rows.push(TraceRow {
                step: stepper.steps_taken(),
                elapsed,
                residual: res,
                error: Some(relative_error_in(&sample.1, reference, region.as_deref())),
                error_all: Some(relative_error(&sample.1, reference)),
            });
        }
        if let Some(bar) = progress {
            bar.set_position(stepper.steps_taken() as u64);
            bar.set_message(format!("residual {res:.2e}"));
        }
        prev = sample;
        if !res.is_finite() {
            break;
        }
        if res < settings.tolerance && stepper.steps_taken() >= arrival {
            converged = true;
            break;
        }
    }
    if stepper.steps_taken() == 0 {
        // A zero cap: report the start state.
        res = 0.0;
    }
    // The exact density of the final state.
    let t = Instant::now();
    let density = if prev.0 == stepper.steps_taken() {
        prev.1
    } else {
        stepper.density(first)?
    };
    let moment = match problem.moment {
        true => Some(stepper.moment()?),
        false => None,
    };
    elapsed += t.elapsed().as_secs_f64();
    let state = SteadyState {
        density,
        moment,
        start: None,
        steps: stepper.steps_taken(),
        residual: res,
        converged,
        seconds: elapsed,
    };
    Ok((state, rows))
}
