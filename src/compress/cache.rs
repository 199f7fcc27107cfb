//! Compressed bakes in the bake cache, beside the bakes they come from. The name holds the
//! plain bake's key and a hash of the codec and of the stored blocks, so a new threshold or
//! an edited mesh gets a new file while moving instances never does.

use std::path::{Path, PathBuf};

use super::access::accessed_blocks;
use super::{Codec, CompressedBake};
use crate::bake::cache::{candidate_settings, file_stem};
use crate::bake::{key, BakeInput};
use crate::error::Result;
use crate::scene::SceneModel;

/// The blocks model `m` can sample, on `input`'s lattice.
pub fn model_blocks(m: &SceneModel, input: &BakeInput) -> Vec<bool> {
    accessed_blocks(&m.geometry.mesh, input.model_to_lattice, input.dims)
}

/// Where the compression of the plain bake with key `bake_key` lies.
pub fn path(
    cache: &Path,
    input: &BakeInput,
    bake_key: u64,
    codec: &Codec,
    used: &[bool],
) -> PathBuf {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    h.update(&serde_json::to_vec(codec).expect("codec serialises"));
    h.update(&super::file::FORMAT_VERSION.to_le_bytes());
    let bits: Vec<u8> = used.iter().map(|&u| u as u8).collect();
    h.update(&bits);
    cache.join(format!(
        "{}-{bake_key:016x}-{:016x}.fclz",
        file_stem(input),
        h.digest()
    ))
}

/// A cached compression of any bake `m` may use (as bake::cache::plan_input tries them).
pub fn find(
    m: &SceneModel,
    input: &BakeInput,
    ambient: bool,
    cache: &Path,
    codec: &Codec,
    used: &[bool],
) -> Option<(CompressedBake, PathBuf)> {
    candidate_settings(m, ambient).iter().find_map(|s| {
        let p = path(cache, input, key(input, s), codec, used);
        let c = CompressedBake::load(&p).ok()?;
        (c.header.key == format!("{:016x}", key(input, s)) && c.codec == *codec).then_some((c, p))
    })
}

/// Compresses `bake`, and stores it in the cache if `store`.
pub fn compress_into(
    cache: &Path,
    input: &BakeInput,
    bake: &crate::bake::Bake,
    codec: &Codec,
    used: &[bool],
    store: bool,
) -> Result<(CompressedBake, PathBuf)> {
    let c = CompressedBake::with_blocks(bake, used, *codec)?;
    let k = u64::from_str_radix(&bake.header.key, 16).unwrap_or(0);
    let p = path(cache, input, k, codec, used);
    if store {
        c.save(&p)?;
    }
    Ok((c, p))
}
