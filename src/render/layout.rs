//! Structs the shading kernels read (kernels/shade.cl, bake_sample.cl), asserted like
//! accel/layout.rs.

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
    /// Bit 0: baked light; bit 1: the global grid.
    pub flags: u32,
    pub _pad: [u32; 3],
    /// Global grid: slots of the three coarse solutions blended for the sun and of B_0, and
    /// their weights (world frame, shared by every instance).
    pub gslot: [i32; 4],
    pub gw: [f32; 4],
}

pub const FRAME_BAKED: u32 = 1;
pub const FRAME_GLOBAL: u32 = 2;

/// A coarse lattice in the global payload: world to lattice coordinates, dims, first float.
/// Entry 0 is the forest's grid; entry 1 + k the window of the instance at TLAS position k.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtCoarse {
    pub w2l: [[f32; 4]; 3],
    pub dims: [u32; 4],
    pub offset: u32,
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

/// Per model: where its bake lies and how to read it. Plain (codec 0): `offset` is the first
/// float of [slot][band][node] in the payload buffer. Haar (codec 1: f32, 2: f16
/// coefficients; src/compress): `offset` is the first word of its block index in the
/// compressed table, `entries` that of its entries, `values` its first coefficient.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtBake {
    pub m2l: [[f32; 4]; 3],
    pub dims: [u32; 4],
    pub offset: u32,
    pub bands: u32,
    pub rgb_band: [u32; 3],
    pub codec: u32,
    /// Blocks along x, y, z, and slots (entries) per stored block.
    pub blocks: [u32; 4],
    pub entries: u32,
    pub values: u32,
}

pub const CODEC_PLAIN: u32 = 0;
pub const CODEC_HAAR32: u32 = 1;
pub const CODEC_HAAR16: u32 = 2;

/// Channels the shading kernel writes per sample: rgb, alpha, direct rgb, indirect rgb, depth,
/// normal xyz, and the scene instance index + 1 (0: ground or sky).
pub const SHADE_CHANNELS: usize = 15;
/// The instance channel: taken from one sample, not averaged.
pub const INSTANCE_CHANNEL: usize = 14;

const _: () = {
    assert!(size_of::<RtFrame>() == 112);
    assert!(offset_of!(RtFrame, gslot) == 80);
    assert!(size_of::<RtCoarse>() == 80);
    assert!(size_of::<RtLight>() == 32);
    assert!(size_of::<RtBake>() == 112);
    assert!(offset_of!(RtBake, offset) == 64);
    assert!(offset_of!(RtBake, codec) == 84);
    assert!(offset_of!(RtBake, values) == 108);
};

pub fn layout_defines() -> Vec<(&'static str, usize)> {
    vec![
        ("RT_FRAME_SIZE", size_of::<RtFrame>()),
        ("RT_FRAME_OFFSET_GSLOT", offset_of!(RtFrame, gslot)),
        ("RT_COARSE_SIZE", size_of::<RtCoarse>()),
        ("RT_FRAME_BAKED", FRAME_BAKED as usize),
        ("RT_FRAME_GLOBAL", FRAME_GLOBAL as usize),
        ("RT_LIGHT_SIZE", size_of::<RtLight>()),
        ("RT_BAKE_SIZE", size_of::<RtBake>()),
        ("RT_BAKE_OFFSET_OFFSET", offset_of!(RtBake, offset)),
        ("RT_BAKE_OFFSET_CODEC", offset_of!(RtBake, codec)),
        ("RT_BAKE_OFFSET_VALUES", offset_of!(RtBake, values)),
        ("RT_CODEC_PLAIN", CODEC_PLAIN as usize),
        ("RT_CODEC_HAAR32", CODEC_HAAR32 as usize),
        ("RT_CODEC_HAAR16", CODEC_HAAR16 as usize),
        ("RT_SHADE_CHANNELS_HOST", SHADE_CHANNELS),
    ]
}
