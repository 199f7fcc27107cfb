//! The relighting renderer: camera rays, packet tracing on the device, shading with the baked
//! base solutions, and image output.

pub mod animation;
pub mod camera;
pub mod frame;
pub mod global;
pub mod ground;
pub mod job;
pub mod layout;
pub mod lighting;
pub mod output;
pub mod pixels;
pub mod primary;
pub mod probe;
pub mod request;
pub mod spec;
pub mod tracer;
