//! Time stepping a batch of small problems to steady state together (the coarse grid's
//! windows): one in-place stepper holds them all as members ([`InPlaceStepper::batch`]), every
//! launch steps every member, and each member stops by the rules of [`run_to_steady`] on its
//! own: at the check where it converges its density is read and kept, and the batch steps on
//! for the others. Members evolve exactly as they would alone (the same kernels on their own
//! blocks), so each result is the one a solve of it alone returns.
//!
//! [`run_to_steady`]: super::steady::run_to_steady

use std::time::Instant;

use super::inplace::InPlaceStepper;
use super::problem::Problem;
use super::state::{residual, SteadyState};
use super::stepper::{flux_of, Stepper};
use crate::config::SolverSettings;
use crate::error::Result;
use crate::lattice::d3q19::Q;

/// Most members a batch takes, and most device bytes of their states: enough that launches
/// stop dominating small lattices, few enough that a batch's stragglers cost little and that
/// a batch needs less device memory than the forest's own solve beside it.
pub const MAX_MEMBERS: usize = 64;
pub const MAX_BATCH_BYTES: usize = 64 << 20;

/// How many problems of lattice `nodes` (padded) one batch takes.
pub fn batch_size(padded_nodes: usize) -> usize {
    (MAX_BATCH_BYTES / (Q * 4 * padded_nodes).max(1)).clamp(1, MAX_MEMBERS)
}

/// A member still stepping: where its last sample came from and what it was.
struct Open {
    prev_step: usize,
    prev: Vec<f32>,
    region: Option<Vec<bool>>,
    arrival: usize,
    residual: f64,
}

/// Steps `stepper`'s members (loaded with `problems`, in order) until each holds the residual
/// criterion or the cap is hit; their steady states in order. `seconds` of each is the batch's
/// time shared out evenly.
pub fn run_batch_to_steady(
    stepper: &mut InPlaceStepper,
    problems: &[Problem],
    settings: &SolverSettings,
) -> Result<Vec<SteadyState>> {
    let b = problems.len();
    assert_eq!(b, stepper.members());
    let p0 = &problems[0];
    let (first, n) = (p0.first_sampled_direction(), p0.dims.nodes());
    let cap = settings.step_cap(p0.dims);
    let interval = settings.check_every.max(1);
    let t = Instant::now();
    let start = stepper.density(first)?;
    let mut open: Vec<Option<Open>> = problems
        .iter()
        .zip(start.chunks_exact(n))
        .map(|(p, rho)| {
            let region = p.sampled_region();
            let arrival = p.arrival_steps(region.as_deref());
            Some(Open {
                prev_step: 0,
                prev: rho.to_vec(),
                region,
                arrival,
                residual: f64::INFINITY,
            })
        })
        .collect();
    let mut done: Vec<Option<SteadyState>> = (0..b).map(|_| None).collect();
    // Members that stopped at this check, and whether they converged.
    let mut stopping: Vec<(usize, bool)> = Vec::new();
    while stepper.steps_taken() < cap && open.iter().any(Option::is_some) {
        let k = interval.min(cap - stepper.steps_taken());
        // Sampled in the last step's pass, one step behind (as run_to_steady).
        let rho = stepper.step_and_sample(k, first)?;
        let step = stepper.steps_taken() - 1;
        for (m, slot) in open.iter_mut().enumerate() {
            let Some(o) = slot else { continue };
            let sample = &rho[m * n..(m + 1) * n];
            o.residual = residual(sample, &o.prev, step - o.prev_step, o.region.as_deref());
            o.prev_step = step;
            o.prev.copy_from_slice(sample);
            if !o.residual.is_finite() {
                stopping.push((m, false));
            } else if o.residual < settings.tolerance && stepper.steps_taken() >= o.arrival {
                stopping.push((m, true));
            }
        }
        if !stopping.is_empty() {
            finish(stepper, problems, &mut open, &mut done, &stopping, first)?;
            stopping.clear();
        }
    }
    // The cap: whoever is still open stops unconverged.
    let rest: Vec<(usize, bool)> = (0..b)
        .filter(|&m| open[m].is_some())
        .map(|m| (m, false))
        .collect();
    if !rest.is_empty() {
        finish(stepper, problems, &mut open, &mut done, &rest, first)?;
    }
    let seconds = t.elapsed().as_secs_f64() / b as f64;
    Ok(done
        .into_iter()
        .map(|s| {
            let mut s = s.expect("every member stopped");
            s.seconds = seconds;
            s
        })
        .collect())
}

/// The exact density (and flux, if asked) of the state at hand, for the members stopping now.
fn finish(
    stepper: &mut InPlaceStepper,
    problems: &[Problem],
    open: &mut [Option<Open>],
    done: &mut [Option<SteadyState>],
    stopping: &[(usize, bool)],
    first: usize,
) -> Result<()> {
    let n = problems[0].dims.nodes();
    let density = stepper.density(first)?;
    let state = match stopping.iter().any(|&(m, _)| problems[m].moment) {
        true => Some(stepper.state()?),
        false => None,
    };
    for &(m, converged) in stopping {
        let o = open[m].take().expect("an open member");
        let steps = stepper.steps_taken();
        done[m] = Some(SteadyState {
            density: density[m * n..(m + 1) * n].to_vec(),
            moment: match (&state, problems[m].moment) {
                (Some(f), true) => Some(flux_of(&f[m * Q * n..(m + 1) * Q * n], n)),
                _ => None,
            },
            start: stepper.kept_start(m),
            steps,
            residual: if steps == 0 { 0.0 } else { o.residual },
            converged,
            seconds: 0.0,
        });
    }
    Ok(())
}
