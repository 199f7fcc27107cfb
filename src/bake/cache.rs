//! The bake cache: a scene's models are voxelised, and each bake is looked up by its key (the
//! model's lattice content and the bake settings, bake::key) in a cache folder, baked when
//! missing and saved there. Nothing else invalidates a bake, so moving, rotating or
//! re-lighting instances never re-bakes.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::{bake, key, Bake, BakeInput, SolveStat};
use crate::config::BakeSettings;
use crate::error::Result;
use crate::scene::SceneModel;
use crate::solve::SteadySolver;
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

fn file_name(input: &BakeInput, settings: &BakeSettings) -> String {
    let name: String = input
        .model
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{name}-{:016x}.bake", key(input, settings))
}

pub struct CachedBake {
    pub bake: Bake,
    pub path: PathBuf,
    /// True if it was baked now, false if loaded from the cache.
    pub baked: bool,
    pub seconds: f64,
}

/// The model's bake from the cache, or baked and stored. Without ambient light (`ambient` false)
/// a cached bake with B_0 still serves; a new one leaves B_0 out.
pub fn ensure(
    m: &SceneModel,
    ambient: bool,
    cache: &Path,
    solver: &mut dyn SteadySolver,
    on_unit: impl FnMut(&SolveStat),
) -> Result<CachedBake> {
    let t = Instant::now();
    let input = model_input(m)?;
    let full = m.bake.clone();
    let lean = BakeSettings {
        ambient: full.ambient && ambient,
        ..full.clone()
    };
    for s in [&full, &lean] {
        let path = cache.join(file_name(&input, s));
        if path.exists() {
            if let Ok(bake) = Bake::load_expecting(&path, &input, s) {
                return Ok(CachedBake {
                    bake,
                    path,
                    baked: false,
                    seconds: t.elapsed().as_secs_f64(),
                });
            }
        }
    }
    let bake = bake(&input, &lean, solver, on_unit)?;
    let path = cache.join(file_name(&input, &lean));
    bake.save(&path)?;
    Ok(CachedBake {
        bake,
        path,
        baked: true,
        seconds: t.elapsed().as_secs_f64(),
    })
}
