//! What the lattice kernels (kernels/lb_step.cl, lb_step_aa.cl, lb_sweep.cl) share with the host: the
//! `LbParams` struct, the D3Q19 tables and the generated collision code, registered with the
//! OpenCL program as one [`Parts`].

use bytemuck::{Pod, Zeroable};

use crate::cl::prelude::Parts;
use crate::kernel_struct;
use crate::lattice::collision::{
    collide_dense_source, collide_source, index_defines, scatter_source, K_MIXED, K_UNIFORM,
    POS_DEFINE,
};
use crate::lattice::d3q19::{C, OPP, Q, W};
use crate::lattice::grid::{GHOST, LANES};

/// The kernel's line word: moves in the low bits, the ground flag in the top bit.
pub const LINE_LAST: u32 = 1 << 31;
pub const LINE_LEN: u32 = LINE_LAST - 1;

/// Lattice geometry and boundary values for `lb_step_*` and `lb_density`.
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
    /// Albedo of the ground that is the bottom face; negative: no ground, the face is held.
    pub ground: f32,
    pub _pad3: [u32; 3],
}

kernel_struct!(LbParams as "LbParams" {
    "uint nx" => nx, "uint ny" => ny, "uint nz" => nz,
    "uint px" => px, "uint py" => py, "uint pz" => pz,
    "ulong stride" => stride,
    "float bc[20]" => bc, "float ground" => ground,
});

const _: () = assert!(Q < 20);

/// The lattice layer's share of the program.
pub fn kernel_parts() -> Parts {
    let table = |name: &str, ty: &str, v: Vec<String>| {
        format!("__constant {ty} {name}[LB_Q] = {{{}}};\n", v.join(", "))
    };
    let mut p = Parts::default()
        .shared::<LbParams>()
        .define("LB_Q", Q)
        .define("LB_GHOST", GHOST)
        .define("LB_LANES", LANES)
        .define("LB_SW_LEN", format!("{LINE_LEN}u"))
        .define("LB_SW_LAST", format!("{LINE_LAST}u"));
    for (axis, name) in ["LB_CX", "LB_CY", "LB_CZ"].iter().enumerate() {
        p = p.code(table(
            name,
            "int",
            C.iter().map(|c| c[axis].to_string()).collect(),
        ));
    }
    p.code(table(
        "LB_OPP",
        "int",
        OPP.iter().map(|o| o.to_string()).collect(),
    ))
    .code(table(
        "LB_W",
        "float",
        W.iter().map(|w| format!("{w:.9e}f")).collect(),
    ))
    .code(index_defines())
    .code(POS_DEFINE)
    .code(K_UNIFORM)
    .code(K_MIXED)
    .code(collide_source())
    .code(collide_dense_source())
    .code(scatter_source())
    .source("lb_step.cl", include_str!("../../kernels/lb_step.cl"))
    .source("lb_step_aa.cl", include_str!("../../kernels/lb_step_aa.cl"))
    .source("lb_sweep.cl", include_str!("../../kernels/lb_sweep.cl"))
}
