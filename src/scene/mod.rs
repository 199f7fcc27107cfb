//! Scene description: plant models (OBJ) and materials' optics.

pub mod obj;
pub mod optics;
pub mod plant;
