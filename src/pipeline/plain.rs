//! Plain bakes of a scene's models: each model voxelised once into its bake input, its bake
//! looked up in the cache (read once, while checking the key), else a job that makes it.

use std::path::PathBuf;

use super::cache::Cache;
use crate::bake::jobs::Job;
use crate::bake::{Bake, BakeHeader, BakeInput, Quantity};
use crate::compress::CompressedBake;
use crate::config::BakeSettings;
use crate::error::Result;
use crate::scene::SceneModel;
use crate::voxels::voxelize::voxelize_in;

/// A model's bake input: its voxelised lattice.
pub fn model_input(m: &SceneModel) -> Result<BakeInput> {
    let ground = m.bake.ground_albedo.is_some();
    // The bake's host copy and one solve (19 directions and the medium, f32) come next: refuse
    // a lattice whose bake cannot be held before voxelising it.
    let frame = crate::voxels::voxelize::LatticeFrame::fit(m.bounds, m.bake.size, 1)?;
    let d = frame.dims;
    crate::budget::check(
        &format!(
            "model {:?}: its bake on {}x{}x{} nodes",
            m.name, d.nx, d.ny, d.nz
        ),
        (crate::bake::plan(&m.bake).bytes(d.nodes()) + m.bake.solver.device_bytes(d)) as f64,
        "use a smaller lattice ([bake] size or the model's lattice)",
    )?;
    let v = voxelize_in(&m.geometry.mesh, m.bake.size, ground)?;
    Ok(BakeInput {
        model: m.name.clone(),
        dims: v.frame.dims,
        nu: v.nu,
        wood_share: v.wood_share,
        model_to_lattice: v.frame.model_to_lattice().as_mat4(),
    })
}

/// A model's bake as the renderer holds it.
pub enum BakeData {
    Plain(Bake),
    Compressed(CompressedBake),
}

impl BakeData {
    pub fn header(&self) -> &BakeHeader {
        match self {
            BakeData::Plain(b) => &b.header,
            BakeData::Compressed(c) => &c.header,
        }
    }

    /// Bytes on the device.
    pub fn bytes(&self) -> usize {
        match self {
            BakeData::Plain(b) => b.header.payload_bytes(),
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

/// A model's bake as planned: where it lies in the cache, the bake itself when the cache had
/// it, else the job that makes it.
pub struct ModelPlan {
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

/// Whether `have` holds every base solution of `need`.
pub fn holds(have: &[usize], need: &[usize]) -> bool {
    need.iter().all(|j| have.contains(j))
}

/// Plans model `m`'s bake on its voxelised `input`, for base solutions `need` (its reach,
/// pipeline::reach). A cached bake holding them all serves as it is (without ambient light,
/// `ambient` false, one with B_0 too); one holding some gets a job for the rest, merged into
/// it; else a new bake of `need`, without B_0 when there is no ambient light.
pub fn plan_model(
    m: &SceneModel,
    input: &BakeInput,
    ambient: bool,
    cache: &Cache,
    need: &[usize],
) -> ModelPlan {
    let [full, lean] = candidate_settings(m, ambient);
    let mut partial = None;
    for s in [&full, &lean] {
        let path = cache.plain(input, s);
        if let Ok(b) = Bake::load_expecting(&path, input, s) {
            if holds(&b.header.solutions, need) {
                return ModelPlan {
                    path,
                    cached: Some(b),
                    job: None,
                };
            }
            let missing: Vec<usize> = need
                .iter()
                .copied()
                .filter(|j| !b.header.solutions.contains(j))
                .collect();
            // A partial bake grows only if its settings plan what is missing (B_0 needs
            // `ambient`).
            if partial.is_none() && holds(&crate::bake::plan(s).solutions, &missing) {
                partial = Some((s.clone(), path, missing));
            }
        }
    }
    let (settings, path, solutions) =
        partial.unwrap_or_else(|| (lean.clone(), cache.plain(input, &lean), need.to_vec()));
    let job = Job {
        label: m.name.clone(),
        input: input.clone(),
        settings,
        quantity: Quantity::Scattered,
        path: path.clone(),
        solutions,
        durable: true,
    };
    ModelPlan {
        path,
        cached: None,
        job: Some(job),
    }
}
