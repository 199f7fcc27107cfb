//! The bake cache: a scene's models are voxelised, and each bake is looked up by its key (the
//! model's lattice content and the bake settings, bake::key) in a cache folder, baked when
//! missing and saved there. Nothing else invalidates a bake, so moving, rotating or
//! re-lighting instances never re-bakes.

use std::path::{Path, PathBuf};

use super::jobs::Job;
use super::{key, Bake, BakeInput, Quantity};
use crate::compress::CompressedBake;
use crate::config::BakeSettings;
use crate::error::Result;
use crate::scene::SceneModel;
use crate::voxels::voxelize::voxelize;

/// `explicit`, else $FORESTCL_CACHE, else $XDG_CACHE_HOME/forestcl, else ~/.cache/forestcl,
/// else .forestcl-cache in the current folder.
pub fn cache_dir(explicit: Option<&Path>) -> PathBuf {
    if let Some(p) = explicit {
        return p.to_path_buf();
    }
    let env = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    env("FORESTCL_CACHE")
        .or_else(|| env("XDG_CACHE_HOME").map(|p| p.join("forestcl")))
        .or_else(|| env("HOME").map(|p| p.join(".cache/forestcl")))
        .unwrap_or_else(|| PathBuf::from(".forestcl-cache"))
}

/// A model's bake input: its voxelised lattice.
pub fn model_input(m: &SceneModel) -> Result<BakeInput> {
    let v = voxelize(&m.geometry.mesh, m.bake.size)?;
    Ok(BakeInput {
        model: m.name.clone(),
        dims: v.frame.dims,
        nu: v.nu,
        wood_share: v.wood_share,
        model_to_lattice: v.frame.model_to_lattice().as_mat4(),
    })
}

/// The model's name made safe for a file name.
pub fn file_stem(input: &BakeInput) -> String {
    input
        .model
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn file_name(input: &BakeInput, settings: &BakeSettings) -> String {
    format!("{}-{:016x}.bake", file_stem(input), key(input, settings))
}

/// A model's bake as the renderer holds it.
pub enum BakeData {
    Plain(Bake),
    Compressed(CompressedBake),
}

impl BakeData {
    pub fn header(&self) -> &crate::bake::BakeHeader {
        match self {
            BakeData::Plain(b) => &b.header,
            BakeData::Compressed(c) => &c.header,
        }
    }

    /// Bytes on the device.
    pub fn bytes(&self) -> usize {
        match self {
            BakeData::Plain(b) => 4 * b.payload.len(),
            BakeData::Compressed(c) => c.bytes(),
        }
    }
}

pub struct CachedBake {
    pub bake: BakeData,
    pub path: PathBuf,
    /// True if it was baked by this run, false if it was in the cache.
    pub baked: bool,
}

/// A model's bake as planned: its input, where it lies in the cache, the bake itself when the
/// cache had it (read once, while checking its key), else the job that makes it.
pub struct ModelPlan {
    pub input: BakeInput,
    pub path: PathBuf,
    pub cached: Option<Bake>,
    pub job: Option<Job>,
}

impl ModelPlan {
    /// The bake: the one the cache had, or the file the job has written since.
    pub fn take_bake(&mut self) -> Result<CachedBake> {
        let baked = self.cached.is_none();
        let bake = match self.cached.take() {
            Some(b) => b,
            None => Bake::load(&self.path)?,
        };
        Ok(CachedBake {
            bake: BakeData::Plain(bake),
            path: self.path.clone(),
            baked,
        })
    }
}

/// Plans model `m`'s bake. Without ambient light (`ambient` false) a cached bake with B_0
/// still serves; a new one leaves B_0 out.
pub fn plan_model(m: &SceneModel, ambient: bool, cache: &Path) -> Result<ModelPlan> {
    plan_input(m, model_input(m)?, ambient, cache)
}

/// The settings a cached bake of `m` may have been made with, in the order they are tried:
/// the model's own, then without B_0 when the scene has no ambient light.
pub fn candidate_settings(m: &SceneModel, ambient: bool) -> [BakeSettings; 2] {
    let full = m.bake.clone();
    let lean = BakeSettings {
        ambient: full.ambient && ambient,
        ..full.clone()
    };
    [full, lean]
}

/// [`plan_model`] with the model already voxelised.
pub fn plan_input(
    m: &SceneModel,
    input: BakeInput,
    ambient: bool,
    cache: &Path,
) -> Result<ModelPlan> {
    let [full, lean] = candidate_settings(m, ambient);
    for s in [&full, &lean] {
        let path = cache.join(file_name(&input, s));
        if let Ok(b) = Bake::load_expecting(&path, &input, s) {
            return Ok(ModelPlan {
                input,
                path,
                cached: Some(b),
                job: None,
            });
        }
    }
    let path = cache.join(file_name(&input, &lean));
    let job = Job {
        label: m.name.clone(),
        input: input.clone(),
        settings: lean,
        quantity: Quantity::Scattered,
        path: path.clone(),
    };
    Ok(ModelPlan {
        input,
        path,
        cached: None,
        job: Some(job),
    })
}
