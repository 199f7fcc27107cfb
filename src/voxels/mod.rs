//! Density fields on a model's lattice: the built-in procedural crown, and exact clipping of
//! leaf triangles to cells (the start of voxelising real models).

pub mod builtin;
pub mod clip;
pub mod mesh;
pub mod voxelize;
