//! Haar-wavelet compression of baked fields (the paper's section 4.2), groundwork for issue 6:
//! the block layout, the transform, thresholding, the compressed file (file.rs) and the
//! plain-Rust reconstruction that a shading kernel will mirror. Not yet used by the renderer.
//!
//! Blocks: the lattice is cut into blocks of 3^3 nodes, each stored as 4^3 values: its own 27
//! and the forward neighbours (x + 3, y + 3, z + 3, clamped at the lattice edge), so the 2^3
//! neighbourhood of any sample whose floor lies in the block is inside one block. Each block
//! is transformed by a two-level 3D Haar transform (average and half-difference, exactly
//! invertible up to rounding); coefficients with magnitude below the threshold are dropped and
//! the rest stored with a 64-bit mask. Blocks whose 64 values are all zero are not stored.

pub mod field;
pub mod file;
pub mod haar;
