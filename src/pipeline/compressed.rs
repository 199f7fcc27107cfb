//! Compressed bakes in the cache, beside the plain bakes they come from: found under any
//! settings a plain bake of the model may have, or made from a plain bake and stored.

use std::path::PathBuf;

use super::cache::Cache;
use super::plain::candidate_settings;
use crate::bake::{key, Bake, BakeInput};
use crate::compress::access::accessed_blocks;
use crate::compress::{Codec, CompressedBake};
use crate::error::Result;
use crate::scene::SceneModel;

/// The blocks model `m` can sample, on `input`'s lattice (and the ground under it, when its
/// bake has one).
pub fn model_blocks(m: &SceneModel, input: &BakeInput) -> Vec<bool> {
    let ground = m.bake.ground_albedo.is_some();
    accessed_blocks(&m.geometry.mesh, input.model_to_lattice, input.dims, ground)
}

/// A cached compression of any bake `m` may use (tried as plain::plan_model tries them).
pub fn find(
    m: &SceneModel,
    input: &BakeInput,
    ambient: bool,
    cache: &Cache,
    codec: &Codec,
    used: &[bool],
) -> Option<(CompressedBake, PathBuf)> {
    candidate_settings(m, ambient).iter().find_map(|s| {
        let k = key(input, s);
        let p = cache.compressed(input, k, codec, used);
        let c = CompressedBake::load(&p).ok()?;
        (c.header.key == k && c.codec == *codec).then_some((c, p))
    })
}

/// Compresses `bake`, and stores it in the cache if `store`.
pub fn compress_into(
    cache: &Cache,
    input: &BakeInput,
    bake: &Bake,
    codec: &Codec,
    used: &[bool],
    store: bool,
) -> Result<(CompressedBake, PathBuf)> {
    let c = CompressedBake::with_blocks(bake, used, *codec)?;
    let p = cache.compressed(input, bake.header.key, codec, used);
    if store {
        c.save(&p)?;
    }
    Ok((c, p))
}
