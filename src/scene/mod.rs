//! Scene description: so far, materials' optics.

pub mod optics;
