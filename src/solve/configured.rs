//! The solver a bake's settings name (`[bake.solver] method`), on one back-end. Both kinds
//! are kept between solves, so a bake that mixes them still allocates device memory once each.

use super::problem::Problem;
use super::steady::{Backend, SteadySolver, SteadyState, TimeStepping};
use super::sweep::TransportSweep;
use crate::config::{Method, SolverSettings};
use crate::error::Result;
use crate::progress::Progress;

pub struct ConfiguredSolver {
    time: TimeStepping,
    sweep: TransportSweep,
}

impl ConfiguredSolver {
    pub fn new(backend: Backend) -> Self {
        ConfiguredSolver {
            time: TimeStepping::new(backend.clone()),
            sweep: TransportSweep::new(backend),
        }
    }
}

impl SteadySolver for ConfiguredSolver {
    fn solve(
        &mut self,
        problem: &Problem,
        settings: &SolverSettings,
        progress: Option<&Progress>,
    ) -> Result<SteadyState> {
        match settings.method {
            Method::TimeStepping => self.time.solve(problem, settings, progress),
            Method::Sweep => self.sweep.solve(problem, settings, progress),
        }
    }

    fn solve_batch(
        &mut self,
        problems: &[Problem],
        settings: &SolverSettings,
    ) -> Result<Vec<SteadyState>> {
        match settings.method {
            Method::TimeStepping => self.time.solve_batch(problems, settings),
            Method::Sweep => self.sweep.solve_batch(problems, settings),
        }
    }
}
