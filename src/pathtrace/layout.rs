//! What the path-tracing kernels (kernels/path.cl) share with the host.

use bytemuck::{Pod, Zeroable};

use crate::cl::prelude::Parts;
use crate::kernel_struct;

/// Per bounce: the scales rendering applies to sky and indirect sunlight (so the reference
/// answers the same question), which bounce this is, and where paths end.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PtParams {
    /// Sky radiance arriving at surfaces, times the sky colour (`[lighting] ambient`).
    pub sky_scale: f32,
    /// Sunlight after one or more bounces, times the sun (`[lighting] indirect`).
    pub sun_scale: f32,
    /// The bounce (0: the camera ray's hit).
    pub depth: u32,
    /// Paths end after this many bounces.
    pub max_depth: u32,
    /// Russian roulette from this bounce on.
    pub rr_depth: u32,
    pub _pad: [u32; 3],
}

kernel_struct!(PtParams as "PtParams" {
    "float sky_scale" => sky_scale, "float sun_scale" => sun_scale, "uint depth" => depth,
    "uint max_depth" => max_depth, "uint rr_depth" => rr_depth,
});

/// The path tracer's share of the program (after render's: it uses rt_surface).
pub fn kernel_parts() -> Parts {
    Parts::default()
        .shared::<PtParams>()
        .source("path.cl", include_str!("../../kernels/path.cl"))
}
