//! Structs and constants the shading kernels read (kernels/shade.cl, bake_sample.cl), each
//! described once like accel/layout.rs.

use bytemuck::{Pod, Zeroable};

use crate::cl::prelude::Parts;
use crate::kernel_struct;

/// Per frame: sun (direction toward it, w = 1 above the horizon), sun colour times intensity,
/// sky colour, ground albedo (w = ambient scale on the ground), and whether bakes take part.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtFrame {
    pub sun_dir: [f32; 4],
    pub sun_rgb: [f32; 4],
    pub sky_rgb: [f32; 4],
    pub ground_rgb: [f32; 4],
    /// Bit 0: baked light; bit 1: the global grid; bit 2: the ground lit from the plants'
    /// bakes (render::ground).
    pub flags: u32,
    pub _pad: [u32; 3],
    /// Global grid: slots of the three coarse solutions blended for the sun and of B_0, and
    /// their weights (world frame, shared by every instance).
    pub gslot: [i32; 4],
    pub gw: [f32; 4],
    /// The ground map (render::ground::GroundMap): x0, y0, 1 / cell, unused; nx, ny, 0, 0.
    pub gmap: [f32; 4],
    pub gmap_dims: [u32; 4],
}

/// The camera as kernels/camera.cl makes its rays (render::camera::Camera in f32): the eye,
/// its axes, the image plane's half extents (tan(fov / 2) times the aspect ratio, and
/// tan(fov / 2)), and the image: width, height, samples per pixel and strata per side.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct RtCamera {
    pub position: [f32; 4],
    pub forward: [f32; 4],
    pub right: [f32; 4],
    pub up: [f32; 4],
    pub scale: [f32; 4],
    pub image: [u32; 4],
}

pub const FRAME_BAKED: u32 = 1;
pub const FRAME_GLOBAL: u32 = 2;
pub const FRAME_GROUND: u32 = 4;

/// A coarse lattice in the global payload: world to lattice coordinates, dims, first float.
/// Entry 0 is the forest's grid; entry 1 + k the window of the instance at TLAS position k.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtCoarse {
    pub w2l: [[f32; 4]; 3],
    pub dims: [u32; 4],
    pub offset: u32,
    /// The albedo its lattice's ground emits with (bake::lattice_ground_albedo, luminance);
    /// -1: no ground.
    pub ground: f32,
    pub _pad: [u32; 2],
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
/// float of its fields in the payload buffer, laid out by `lighting::plain_device_layout`.
/// Haar (codec 1: f32, 2: f16 coefficients; src/compress): `offset` is the first word of its
/// block index in the compressed table, `entries` that of its entries, `values` its first
/// coefficient.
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
    /// With flux vectors (BakeHeader::moments): the slot of the first, i.e. the number of
    /// density slots; the flux axis k of density slot s is slot `moments + 3 s + k`. 0: none.
    pub moments: u32,
    /// The albedo its lattice's ground emits with (bake::lattice_ground_albedo) for the red,
    /// green and blue bands; -1: no ground in the bake.
    pub ground: [f32; 3],
}

pub const CODEC_PLAIN: u32 = 0;
pub const CODEC_HAAR32: u32 = 1;
pub const CODEC_HAAR16: u32 = 2;

/// Channels the shading kernel writes per sample, first channel of each quantity: rgb, alpha,
/// direct rgb, indirect rgb, depth, normal xyz, the scene instance index + 1 (0: ground or
/// sky), and the leaf share.
pub const CH_RGB: usize = 0;
pub const CH_ALPHA: usize = 3;
pub const CH_DIRECT: usize = 4;
pub const CH_INDIRECT: usize = 7;
pub const CH_DEPTH: usize = 10;
pub const CH_NORMAL: usize = 11;
/// The instance channel: taken from one sample, not averaged.
pub const CH_INSTANCE: usize = 14;
/// The share of the pixel's samples that hit a leaf (0 on bark, ground and sky): lets `eval`
/// tell leaf from bark errors.
pub const CH_LEAF: usize = 15;
pub const SHADE_CHANNELS: usize = 16;

kernel_struct!(RtFrame as "RtFrame" {
    "float4 sun_dir" => sun_dir, "float4 sun_rgb" => sun_rgb, "float4 sky_rgb" => sky_rgb,
    "float4 ground_rgb" => ground_rgb, "uint flags" => flags,
    "int gslot[4]" => gslot, "float gw[4]" => gw, "float4 gmap" => gmap,
    "uint gmap_dims[4]" => gmap_dims,
});
kernel_struct!(RtCamera as "RtCamera" {
    "float4 position" => position, "float4 forward" => forward, "float4 right" => right,
    "float4 up" => up, "float4 scale" => scale, "uint image[4]" => image,
});
kernel_struct!(RtCoarse as "RtCoarse" {
    "float4 w2l[3]" => w2l, "uint dims[4]" => dims, "uint offset" => offset,
    "float ground" => ground,
});
kernel_struct!(RtLight as "RtLight" { "int slot[4]" => slot, "float w[4]" => w });
kernel_struct!(RtBake as "RtBake" {
    "float4 m2l[3]" => m2l, "uint dims[4]" => dims, "uint offset" => offset,
    "uint bands" => bands, "uint rgb_band[3]" => rgb_band, "uint codec" => codec,
    "uint blocks[4]" => blocks, "uint entries" => entries, "uint values" => values,
    "uint moments" => moments, "float ground[3]" => ground,
});

/// Sampled density of B_0 under open sky: 18 directions at 1.
pub const OPEN_SKY: f64 = 18.0;

/// The shading layer's share of the program (the compressed-bake constants come from
/// compress::kernel_parts).
pub fn kernel_parts() -> Parts {
    use crate::global::{SCALE_EPS_SKY, SCALE_EPS_SUN, SCALE_MAX};
    Parts::default()
        // One side's irradiance from a field of density rho and flux J (first-order in
        // angle): 5 rho / 18 -+ J.n / 2. The host folds 5/18 into the blend weights, so J's
        // factor in those units is (1/2) / (5/18) = 9/5.
        .define_f32("RT_MOMENT_SCALE", 1.8)
        .shared::<RtFrame>()
        .shared::<RtCamera>()
        .shared::<RtCoarse>()
        .shared::<RtLight>()
        .shared::<RtBake>()
        .define("RT_FRAME_BAKED", format!("{FRAME_BAKED}u"))
        .define("RT_FRAME_GLOBAL", format!("{FRAME_GLOBAL}u"))
        .define("RT_FRAME_GROUND", format!("{FRAME_GROUND}u"))
        .define("RT_CODEC_PLAIN", format!("{CODEC_PLAIN}u"))
        .define("RT_CODEC_HAAR32", format!("{CODEC_HAAR32}u"))
        .define("RT_CODEC_HAAR16", format!("{CODEC_HAAR16}u"))
        .define("RT_CH_RGB", CH_RGB)
        .define("RT_CH_ALPHA", CH_ALPHA)
        .define("RT_CH_DIRECT", CH_DIRECT)
        .define("RT_CH_INDIRECT", CH_INDIRECT)
        .define("RT_CH_DEPTH", CH_DEPTH)
        .define("RT_CH_NORMAL", CH_NORMAL)
        .define("RT_CH_INSTANCE", CH_INSTANCE)
        .define("RT_CH_LEAF", CH_LEAF)
        .define("RT_SHADE_CHANNELS", SHADE_CHANNELS)
        .define_f32("RT_OPEN_SKY", OPEN_SKY as f32)
        .define_f32("RT_SCALE_EPS_SUN", SCALE_EPS_SUN)
        .define_f32("RT_SCALE_EPS_SKY", SCALE_EPS_SKY)
        .define_f32("RT_SCALE_MAX", SCALE_MAX)
        .source(
            "bake_sample.cl",
            include_str!("../../kernels/bake_sample.cl"),
        )
        .source("camera.cl", include_str!("../../kernels/camera.cl"))
        .source("shade.cl", include_str!("../../kernels/shade.cl"))
}
