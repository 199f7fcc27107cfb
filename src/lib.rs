// Index loops read like the equations (Omega_ij, c_ia) in the lattice maths.
#![allow(clippy::needless_range_loop)]
//! forestcl: relighting forest scenes with lattice-Boltzmann global illumination, after
//! J. E. Steele and R. Geist, "Relighting Forest Ecosystems", ISVC 2009.
//!
//! Pipeline, one module each: scene -> voxels -> lattice (model) -> solve -> bake, with OpenCL
//! plumbing in `cl` and file formats in `io`.

pub mod bake;
pub mod cl;
pub mod config;
pub mod error;
pub mod io;
pub mod lattice;
pub mod progress;
pub mod scene;
pub mod solve;
pub mod voxels;

pub use error::{Error, Result};
