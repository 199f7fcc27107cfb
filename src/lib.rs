// Index loops read like the equations (Omega_ij, c_ia) in the lattice maths.
#![allow(clippy::needless_range_loop)]
//! forestcl: relighting forest scenes with lattice-Boltzmann global illumination, after
//! J. E. Steele and R. Geist, "Relighting Forest Ecosystems", ISVC 2009.
//!
//! Pipeline, one module each: scene -> voxels -> lattice (model) -> solve -> bake (compress,
//! global) -> pipeline (what a scene needs, cached) -> accel -> render -> report, with OpenCL
//! plumbing in `cl` (the layers register their kernels in `kernels`), MPI in `dist` and file
//! formats in `io`. docs/architecture.md draws it.
//!
//! Relighting blends three base solutions per sun direction. Which three, and with what
//! weights, for sunlight travelling down and a little towards +x (the direction photons
//! travel, in the model's lattice frame):
//!
//! ```
//! use forestcl::lattice::basis::select;
//!
//! let b = select([0.2, 0.0, -1.0]).unwrap();
//! assert_eq!(b.indices[0], 6); // -z, the axial direction nearest the sun's travel
//! assert!((b.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
//! ```
//!
//! A solve, on the first OpenCL device (PoCL on a CPU is enough); a command creates the
//! runtime once and hands it to what launches kernels:
//!
//! ```no_run
//! use forestcl::config::SolverSettings;
//! use forestcl::lattice::{d3q19::Q, grid::{Boundary, Dims}, omega::{Medium, Omega, Transport}};
//! use forestcl::solve::{Backend, Problem, SteadySolver, TimeStepping};
//!
//! let dims = Dims::cube(32)?;
//! let omega = Omega::new(Medium::new(0.3, 0.7, 0.1)?, Transport::Absorbing, 0.2)?;
//! let sky_from_above = Boundary::base(6);
//! let p = Problem::new(dims, vec![0.2; dims.nodes()], omega, sky_from_above, vec![0.0; Q * dims.nodes()]);
//! let rt = forestcl::kernels::runtime()?;
//! let state = TimeStepping::new(Backend::OpenCl(rt)).solve(&p, &SolverSettings::default(), None)?;
//! println!("{} steps, converged: {}", state.steps, state.converged);
//! # Ok::<(), forestcl::Error>(())
//! ```

pub mod accel;
pub mod bake;
pub mod budget;
pub mod cl;
pub mod compress;
pub mod config;
pub mod decision;
pub mod dist;
pub mod error;
pub mod global;
pub mod io;
pub mod kernels;
pub mod lattice;
pub mod pathtrace;
pub mod pipeline;
pub mod progress;
pub mod random;
pub mod render;
pub mod report;
pub mod scene;
pub mod solve;
pub mod voxels;

pub use error::{Error, Result};
