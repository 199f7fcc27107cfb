//! Structs the shading kernels read (kernels/shade.cl), asserted like accel/layout.rs.

use bytemuck::{Pod, Zeroable};
use std::mem::{offset_of, size_of};

/// Per frame: sun (direction toward it, w = 1 above the horizon), sun colour times intensity,
/// sky colour, ground albedo (w = ambient scale on the ground), and whether bakes take part.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtFrame {
    pub sun_dir: [f32; 4],
    pub sun_rgb: [f32; 4],
    pub sky_rgb: [f32; 4],
    pub ground_rgb: [f32; 4],
    pub flags: u32,
    pub _pad: [u32; 3],
}

/// Per instance (TLAS order): payload slots of the three blended base solutions and of B_0
/// (-1: none), with their weights (see kernels/shade.cl for what they fold in).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtLight {
    pub slot: [i32; 4],
    pub w: [f32; 4],
}

/// Per model: where its bake lies in the payload buffer and how to index it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtBake {
    pub m2l: [[f32; 4]; 3],
    pub dims: [u32; 4],
    pub offset: u32,
    pub bands: u32,
    pub rgb_band: [u32; 3],
    pub _pad: [u32; 3],
}

/// Channels the shading kernel writes per sample.
pub const SHADE_CHANNELS: usize = 14;

const _: () = {
    assert!(size_of::<RtFrame>() == 80);
    assert!(size_of::<RtLight>() == 32);
    assert!(size_of::<RtBake>() == 96);
    assert!(offset_of!(RtBake, offset) == 64);
};

pub fn layout_defines() -> Vec<(&'static str, usize)> {
    vec![
        ("RT_FRAME_SIZE", size_of::<RtFrame>()),
        ("RT_LIGHT_SIZE", size_of::<RtLight>()),
        ("RT_BAKE_SIZE", size_of::<RtBake>()),
        ("RT_BAKE_OFFSET_OFFSET", offset_of!(RtBake, offset)),
        ("RT_SHADE_CHANNELS_HOST", SHADE_CHANNELS),
    ]
}
