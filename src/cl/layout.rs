//! Structs that cross the host/kernel boundary. Each is `#[repr(C)]`, Pod, free of `float3`
//! (16 bytes in OpenCL C), and its size and offsets are asserted here at compile time, in the
//! kernel by `_Static_assert` against values the prelude takes from here, and at start-up by a
//! probe kernel that reports the layout the device compiler actually chose.

use bytemuck::{Pod, Zeroable};
use std::mem::{offset_of, size_of};

use crate::lattice::d3q19::Q;

/// Lattice geometry and boundary values for `lb_step_*` and `lb_density`
/// (`LbParams` in kernels/lb_step.cl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct LbParams {
    /// Real lattice nodes along x, y, z.
    pub nx: u32,
    pub ny: u32,
    pub nz: u32,
    pub _pad0: u32,
    /// Storage extents, real nodes plus one ghost node on each side.
    pub px: u32,
    pub py: u32,
    pub pz: u32,
    pub _pad1: u32,
    /// Storage nodes per direction (px * py * pz): the SoA stride.
    pub stride: u64,
    pub _pad2: u64,
    /// Fixed boundary value per direction (`bc[19]` unused padding).
    pub bc: [f32; 20],
}

const _: () = {
    assert!(size_of::<LbParams>() == 128);
    assert!(offset_of!(LbParams, nx) == 0);
    assert!(offset_of!(LbParams, px) == 16);
    assert!(offset_of!(LbParams, stride) == 32);
    assert!(offset_of!(LbParams, bc) == 48);
    assert!(Q < 20);
};

/// `(name, value)` pairs the prelude turns into `#define`s for the kernel-side asserts.
pub fn layout_defines() -> Vec<(&'static str, usize)> {
    vec![
        ("LB_PARAMS_SIZE", size_of::<LbParams>()),
        ("LB_PARAMS_OFFSET_NX", offset_of!(LbParams, nx)),
        ("LB_PARAMS_OFFSET_PX", offset_of!(LbParams, px)),
        ("LB_PARAMS_OFFSET_STRIDE", offset_of!(LbParams, stride)),
        ("LB_PARAMS_OFFSET_BC", offset_of!(LbParams, bc)),
    ]
}

/// What the probe kernel `layout_probe` (kernels/layout_probe.cl) must report, in its output
/// order: LbParams, then the ray-tracing structs (sizes and offsets, not the flag values).
pub fn expected_probe() -> Vec<u32> {
    layout_defines()
        .into_iter()
        .chain(crate::accel::layout::layout_defines())
        .chain(crate::render::layout::layout_defines())
        .filter(|(name, _)| name.contains("SIZE") || name.contains("OFFSET"))
        .map(|(_, v)| v as u32)
        .collect()
}
