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

use super::batch::run_batch_to_steady;
use super::inplace::{batchable, InPlaceStepper};
use super::opencl::ClStepper;
use super::problem::Problem;
use super::reference::ReferenceStepper;
use super::state::residual;
pub use super::state::{relative_error, relative_error_in, SteadyState, TraceRow};
use super::stepper::Stepper;
use crate::cl::Runtime;
use crate::config::SolverSettings;
use crate::error::Result;
use crate::lattice::grid::Boundary;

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

/// Time stepping to steady state on a chosen back-end. Keeps its stepper between solves of
/// the same lattice, so a bake allocates device memory once.
pub struct TimeStepping {
    backend: Backend,
    stepper: Option<Box<dyn Stepper>>,
    /// The batch stepper, kept between batches of one shape.
    batch: Option<Box<InPlaceStepper>>,
}

impl TimeStepping {
    pub fn new(backend: Backend) -> Self {
        TimeStepping {
            backend,
            stepper: None,
            batch: None,
        }
    }
}

impl SteadySolver for TimeStepping {
    fn solve(
        &mut self,
        problem: &Problem,
        settings: &SolverSettings,
        progress: Option<&Progress>,
    ) -> Result<SteadyState> {
        let backend = &self.backend;
        let stepper = reuse_or_new(
            &mut self.stepper,
            |s| s.reset(problem),
            || new_stepper(backend, problem),
        )?;
        run_to_steady(stepper, problem, settings, progress, None).map(|(s, _)| s)
    }

    fn solve_batch(
        &mut self,
        problems: &[Problem],
        settings: &SolverSettings,
    ) -> Result<Vec<SteadyState>> {
        let rt = match &self.backend {
            Backend::OpenCl(rt)
                if problems.len() > 1 && problems.iter().all(|p| batchable(&problems[0], p)) =>
            {
                rt.clone()
            }
            _ => return solve_each(self, problems, settings),
        };
        let stepper = reuse_or_new(
            &mut self.batch,
            |s| s.reset_batch(problems),
            || Ok(Box::new(InPlaceStepper::batch(&rt, problems)?)),
        )?;
        run_batch_to_steady(stepper, problems, settings)
    }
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
