//! Density fields on a model's lattice. So far: the built-in procedural crown.

pub mod builtin;
