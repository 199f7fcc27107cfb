//! The D3Q19 lighting model: directions and weights, the scattering matrix, basis selection on
//! the 32-face polyhedron, and lattice geometry.

pub mod basis;
pub mod collision;
pub mod d3q19;
pub mod grid;
pub mod oblique;
pub mod omega;
pub mod sun;
