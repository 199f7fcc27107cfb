//! Time stepping to steady state as a [`SteadySolver`]: one problem at a time on a kept
//! stepper, or small problems of one shape stepped together in a batch (solve::batch).

use super::batch::run_batch_to_steady;
use super::inplace::{batchable, InPlaceStepper};
use super::problem::Problem;
use super::steady::{
    new_stepper, reuse_or_new, run_to_steady, solve_each, Backend, SteadySolver, SteadyState,
};
use super::stepper::Stepper;
use crate::config::SolverSettings;
use crate::error::Result;
use crate::progress::Progress;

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
