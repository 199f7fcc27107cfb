//! File output shared by the commands: atomic writes, .npy arrays, PNG images, SVG plots.

pub mod atomic;
pub mod npy;
pub mod png;
pub mod svg;
