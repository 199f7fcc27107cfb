//! File output shared by the commands: atomic writes, .npy arrays, SVG plots.

pub mod atomic;
pub mod npy;
pub mod svg;
