//! Haar-wavelet compression of baked fields (the paper's section 4.2), decompressed by the
//! shading kernel where it samples (kernels/bake_sample.cl, `rt_ccell` and `rt_cslot`).
//!
//! - blocks.rs: 3^3-node blocks stored as 4^3 values with their forward neighbours, so one
//!   block serves any trilinear sample whose lower corner it holds;
//! - haar.rs: the two-level 3D Haar transform of a block and its separable basis;
//! - access.rs: the blocks a model's triangles can sample (the rest are never stored);
//! - bake.rs: thresholding and f16/f32 coefficients, and the plain-Rust sampler the kernel
//!   mirrors;
//! - file.rs: the compressed file, in the bake file's container;
//! - budget.rs: which models to compress to fit a memory budget (where compressed bakes lie
//!   in the cache is pipeline::cache's business).

pub mod access;
pub mod bake;
pub mod blocks;
pub mod budget;
pub mod file;
pub mod haar;

pub use bake::{Codec, CompressedBake, Precision};

use crate::cl::prelude::Parts;

/// The compressed sampler's constants and basis tables, for kernels/bake_sample.cl.
pub fn kernel_parts() -> Parts {
    Parts::default()
        .define("RT_BLOCK_EDGE", format!("{}u", blocks::B))
        .define("RT_NOT_STORED", format!("0x{:08X}u", bake::NOT_STORED))
        .define("RT_ENTRY_WORDS", format!("{}u", bake::ENTRY_WORDS))
        .code(haar::kernel_defines())
}
