//! What a solve costs on the development machine (2 cores, PoCL): the figures `scene check`
//! prints and the global grid's prediction use, fitted to measured bakes (docs/solver.md).

use crate::config::Method;
use crate::lattice::grid::Dims;

/// Lattice updates per second of a model's solves on the development machine (2 cores, PoCL),
/// fitted with [`SECONDS_PER_SOLVE`] to the default scene's bake (129 solves on lattices of
/// 68K-230K nodes in 33 s; docs/solver.md). Small lattices run below the kernel's 128^3 rate.
pub const UPDATES_PER_SECOND: f64 = 6e7;
/// Steps to convergence from the bake's warm start, per node of the lattice's longest edge
/// (65-70 steps on the default scene's 64-node edges).
pub const STEPS_PER_EDGE: f64 = 1.1;
/// Per solve: the uncollided march, upload, convergence checks and read-back.
pub const SECONDS_PER_SOLVE: f64 = 0.1;

/// Sweep passes to the default tolerance (mean 4.5 on the catalpa's bake, benches/bake.rs).
pub const SWEEP_PASSES: f64 = 4.5;
/// Nodes per second of a sweep pass, the work per node of setting a solve up and reading it
/// back included, fitted with [`SWEEP_SECONDS_PER_SOLVE`] to the catalpa's bake at 128 (0.32 s
/// a solve on 1.8 M nodes, benches/bake.rs) and the default scene's (129 solves on 68K-230K
/// nodes in 3.0 s).
pub const SWEEP_NODES_PER_SECOND: f64 = 2.6e7;
/// Per sweep solve, apart from its passes.
pub const SWEEP_SECONDS_PER_SOLVE: f64 = 0.01;

/// Predicted seconds of one solve on lattice `d` with `method`.
pub fn seconds_per_solve(d: Dims, method: Method) -> f64 {
    match method {
        Method::TimeStepping => {
            let steps = STEPS_PER_EDGE * d.nx.max(d.ny).max(d.nz) as f64;
            steps * d.nodes() as f64 / UPDATES_PER_SECOND + SECONDS_PER_SOLVE
        }
        Method::Sweep => {
            SWEEP_PASSES * d.nodes() as f64 / SWEEP_NODES_PER_SECOND + SWEEP_SECONDS_PER_SOLVE
        }
    }
}
