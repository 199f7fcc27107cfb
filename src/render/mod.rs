//! The relighting renderer: camera rays, packet tracing on the device, shading with the baked
//! base solutions, and image output.

pub mod tracer;
