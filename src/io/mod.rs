//! File output shared by the commands: atomic writes, .npy arrays, PNG images, SVG plots,
//! and the sRGB encoding of previews.

pub mod atomic;
pub mod npy;
pub mod png;
pub mod srgb;
pub mod svg;
