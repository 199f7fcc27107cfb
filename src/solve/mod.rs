//! Lattice solves: the problem, the stepping back-ends (OpenCL kernel and plain-Rust
//! reference), steady state behind the [`steady::SteadySolver`] interface (time stepping, and
//! transport sweeps in sweep/), the uncollided beam,
//! and what the lattice kernels share with the host (layout.rs). The error-against-run-time
//! report is in crate::report::convergence.

pub mod batch;
pub mod configured;
pub mod inplace;
pub mod layout;
pub mod opencl;
pub mod problem;
pub mod reference;
pub mod state;
pub mod steady;
pub mod stepper;
pub mod sweep;
pub mod uncollided;

pub use configured::ConfiguredSolver;
pub use problem::{Problem, Start};
pub use steady::{Backend, SteadySolver, SteadyState, TimeStepping};
pub use stepper::Stepper;
