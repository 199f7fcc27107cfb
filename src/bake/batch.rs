//! Solving many units in order, small ones in batches: a run of consecutive units whose
//! problems time-step together (equal small lattices and optics: the coarse grid's windows,
//! four solutions each, sorted by shape) goes to the solver as one batch
//! ([`SteadySolver::solve_batch`], solve/batch.rs), so their launches are shared. Results are
//! the ones each unit solved alone gives (tests/batch.rs).

use std::time::Instant;

use super::{finish_unit, unit_problem, BakeInput, Quantity, SolveStat, Unit};
use crate::config::{BakeSettings, Method};
use crate::error::Result;
use crate::solve::batch::batch_size;
use crate::solve::inplace::batchable;
use crate::solve::steady::SteadySolver;

/// One unit to solve: its model's input, settings and quantity, and the unit.
pub type Item<'a> = (&'a BakeInput, &'a BakeSettings, Quantity, Unit);

/// Solves `items` in order, telling `done` each one's index and result as it is ready.
pub fn solve_units(
    items: &[Item],
    solver: &mut dyn SteadySolver,
    done: &mut dyn FnMut(usize, (Vec<f32>, SolveStat)) -> Result<()>,
) -> Result<()> {
    let mut k = 0;
    while k < items.len() {
        let t = Instant::now();
        let (input, settings, ..) = items[k];
        let first = unit_problem(input, settings, items[k].3)?;
        let cap = match settings.solver.method {
            Method::TimeStepping => batch_size(input.dims.padded_nodes()),
            Method::Sweep => 1,
        };
        let mut problems = vec![first];
        while problems.len() < cap && k + problems.len() < items.len() {
            let (i, s, _, u) = items[k + problems.len()];
            if s.solver != settings.solver || i.dims != input.dims {
                break;
            }
            let p = unit_problem(i, s, u)?;
            if !batchable(&problems[0], &p) {
                break;
            }
            problems.push(p);
        }
        let states = solver.solve_batch(&problems, &settings.solver)?;
        let share = t.elapsed().as_secs_f64() / problems.len() as f64;
        for (m, (problem, state)) in problems.iter().zip(states).enumerate() {
            let (input, _, quantity, u) = items[k + m];
            done(
                k + m,
                finish_unit(input, quantity, u, problem, state, share),
            )?;
        }
        k += problems.len();
    }
    Ok(())
}
