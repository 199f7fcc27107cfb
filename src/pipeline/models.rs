//! The models' bakes as the device will hold them: planned from the cache, the missing ones
//! baked (by a job runner, so over MPI ranks too), then compressed where `[compression]` asks
//! or the memory budget requires (compress::budget). A model whose compression is cached is
//! never read uncompressed.

use std::fmt;

use super::cache::Cache;
use super::compressed::{compress_into, find, model_blocks};
use super::plain::{holds, plan_model, BakeData, CachedBake, ModelPlan};
use crate::bake::jobs::{Job, JobRunner};
use crate::bake::BakeInput;
use crate::compress::budget::{choose, describe, CompressReason};
use crate::config::CompressMode;
use crate::decision::Decision;
use crate::error::Result;
use crate::scene::Scene;

pub struct ModelBakes {
    /// Per model.
    pub bakes: Vec<Option<CachedBake>>,
    /// What compression did and why.
    pub compression: CompressionOutcome,
}

const MB: f64 = 1024.0 * 1024.0;

/// What compression did and why: the decision over the models' uncompressed bytes
/// (compress::budget::describe), which models it compressed, and what the device holds. The
/// text is made where it is printed ([`fmt::Display`]).
#[derive(Clone, Debug, PartialEq)]
pub struct CompressionOutcome {
    pub decision: Decision<CompressReason>,
    /// The compressed models' names, in model order (empty: none is).
    pub compressed: Vec<String>,
    pub models: usize,
    /// Bytes of every bake as the device holds it, and of the same bakes uncompressed.
    pub device_bytes: usize,
    pub raw_bytes: usize,
    /// Uncompressed over compressed bytes of the compressed bakes.
    pub ratio: f64,
}

impl fmt::Display for CompressionOutcome {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let device = self.device_bytes as f64 / MB;
        if self.compressed.is_empty() {
            return write!(
                f,
                "off ({}): bakes {device:.1} MB on the device",
                self.decision
            );
        }
        write!(
            f,
            "{} of {} models ({}): bakes {device:.1} MB on the device, {:.1} MB uncompressed ({:.1} : 1 for {})",
            self.compressed.len(),
            self.models,
            self.decision,
            self.raw_bytes as f64 / MB,
            self.ratio,
            self.compressed.join(", ")
        )
    }
}

/// Plans, bakes and runs the jobs of models `which` for base solutions `want[k]`, returning
/// their plain bakes.
fn plain_bakes(
    scene: &Scene,
    inputs: &[BakeInput],
    want: &[Vec<usize>],
    which: &[usize],
    cache: &Cache,
    runner: &mut dyn JobRunner,
    on_bake: &mut dyn FnMut(&str, usize, usize),
) -> Result<Vec<(usize, CachedBake)>> {
    let ambient = scene.config.lighting.ambient > 0.0;
    let mut plans: Vec<(usize, ModelPlan)> = which
        .iter()
        .map(|&k| {
            let m = &scene.models[k];
            (k, plan_model(m, &inputs[k], ambient, cache, &want[k]))
        })
        .collect();
    let jobs: Vec<Job> = plans.iter().filter_map(|(_, p)| p.job.clone()).collect();
    runner.run(&jobs, on_bake)?;
    plans
        .iter_mut()
        .map(|(k, p)| Ok((*k, p.take_bake()?)))
        .collect()
}

/// Every model's bake, on the models' voxelised `inputs`, holding base solutions `want[k]`
/// (pipeline::reach; a model that wants none gets no bake).
pub fn model_bakes(
    scene: &Scene,
    inputs: &[BakeInput],
    want: &[Vec<usize>],
    cache: &Cache,
    runner: &mut dyn JobRunner,
    on_bake: &mut dyn FnMut(&str, usize, usize),
) -> Result<ModelBakes> {
    let n = scene.models.len();
    let cfg = &scene.config.compression;
    let codec = cfg.codec();
    let ambient = scene.config.lighting.ambient > 0.0;
    let compressing = cfg.mode != CompressMode::Off;
    let used: Vec<Vec<bool>> = if compressing {
        scene
            .models
            .iter()
            .zip(inputs)
            .map(|(m, i)| model_blocks(m, i))
            .collect()
    } else {
        vec![Vec::new(); n]
    };
    let mut hits: Vec<Option<_>> = (0..n)
        .map(|k| {
            compressing
                .then(|| {
                    find(
                        &scene.models[k],
                        &inputs[k],
                        ambient,
                        cache,
                        &codec,
                        &used[k],
                    )
                })
                .flatten()
                .filter(|(c, _)| holds(&c.header.solutions, &want[k]))
        })
        .collect();
    let baked: Vec<usize> = (0..n).filter(|&k| !want[k].is_empty()).collect();
    let need: Vec<usize> = baked
        .iter()
        .copied()
        .filter(|&k| hits[k].is_none())
        .collect();
    let mut plain: Vec<Option<CachedBake>> = (0..n).map(|_| None).collect();
    for (k, b) in plain_bakes(scene, inputs, want, &need, cache, runner, on_bake)? {
        plain[k] = Some(b);
    }
    let raw: Vec<usize> = (0..n)
        .map(|k| match (&hits[k], &plain[k]) {
            (Some((c, _)), _) => c.raw_bytes(),
            (None, Some(b)) => b.bake.bytes(),
            _ => 0,
        })
        .collect();
    let writes = runner.writes();
    let mut made: Vec<Option<CachedBake>> = (0..n).map(|_| None).collect();
    let chosen = choose(&raw, cfg.mode, cfg.budget_bytes(), |k| {
        if let Some((c, p)) = hits[k].take() {
            let bytes = c.bytes();
            made[k] = Some(CachedBake {
                bake: BakeData::Compressed(c),
                path: p,
                baked: false,
            });
            return Ok(bytes);
        }
        let b = plain[k].take().expect("planned above");
        on_bake(&format!("compress {}", scene.models[k].name), 0, 1);
        let BakeData::Plain(p) = &b.bake else {
            unreachable!("plain bakes are planned plain")
        };
        let (c, path) = compress_into(cache, &inputs[k], p, &codec, &used[k], writes)?;
        on_bake(&format!("compress {}", scene.models[k].name), 1, 1);
        let bytes = c.bytes();
        made[k] = Some(CachedBake {
            bake: BakeData::Compressed(c),
            path,
            baked: b.baked,
        });
        Ok(bytes)
    })?;
    // Models with a cached compression that the budget does not need compressed.
    let late: Vec<usize> = baked
        .iter()
        .copied()
        .filter(|&k| !chosen[k] && plain[k].is_none())
        .collect();
    for (k, b) in plain_bakes(scene, inputs, want, &late, cache, runner, on_bake)? {
        plain[k] = Some(b);
    }
    let bakes: Vec<Option<CachedBake>> = (0..n)
        .map(|k| {
            if chosen[k] {
                made[k].take()
            } else {
                plain[k].take()
            }
        })
        .collect();
    let total_raw: usize = raw.iter().sum();
    let total: usize = bakes.iter().flatten().map(|b| b.bake.bytes()).sum();
    let compression = CompressionOutcome {
        decision: describe(total_raw, cfg),
        compressed: (0..n)
            .filter(|&k| chosen[k])
            .map(|k| scene.models[k].name.clone())
            .collect(),
        models: n,
        device_bytes: total,
        raw_bytes: total_raw,
        ratio: ratio(&bakes),
    };
    Ok(ModelBakes { bakes, compression })
}

/// Compression ratio of the compressed bakes among `bakes`.
fn ratio(bakes: &[Option<CachedBake>]) -> f64 {
    let (raw, packed) = bakes
        .iter()
        .flatten()
        .fold((0, 0), |(r, p), b| match &b.bake {
            BakeData::Compressed(c) => (r + c.raw_bytes(), p + c.bytes()),
            BakeData::Plain(_) => (r, p),
        });
    raw as f64 / packed.max(1) as f64
}
