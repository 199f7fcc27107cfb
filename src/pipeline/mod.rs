//! What a scene needs before its first frame, in one place: each model voxelised once, its
//! bake found in the cache or baked (by a job runner: here, or over MPI ranks), compressed
//! where the budget says so, and the coarse global grid when instances shade each other.
//! `render`, `animate`, `bake SCENE` and the reports all call [`scene_bakes`].
//!
//! - cache.rs: the cache folder and the names of everything in it;
//! - plain.rs: voxelising a model and planning its plain bake;
//! - compressed.rs: compressed bakes in the cache;
//! - models.rs: every model's bake under the memory budget;
//! - coarse.rs: the global grid's coarse bakes;
//! - reach.rs: which base solutions the command's suns reach (only those are baked).

pub mod cache;
pub mod coarse;
pub mod compressed;
pub mod models;
pub mod plain;
pub mod reach;

use std::fmt;
use std::time::Instant;

use crate::bake::jobs::JobRunner;
use crate::bake::BakeInput;
use crate::config::Method;
use crate::decision::Decision;
use crate::error::{Error, Result};
use crate::global::{decide, GlobalGrid, GlobalReason};
use crate::scene::Scene;
pub use cache::Cache;
pub use models::CompressionOutcome;
pub use plain::{BakeData, CachedBake};
pub use reach::Reach;

/// Everything baked that a scene's frames read.
pub struct SceneBakes {
    /// Per model, its voxelised lattice (empty when the frames use no baked light).
    pub inputs: Vec<BakeInput>,
    /// Per model, its bake; None when the frames use no baked light.
    pub bakes: Vec<Option<CachedBake>>,
    /// What compression did and why; None when the frames use no baked light.
    pub compression: Option<CompressionOutcome>,
    pub global: Option<GlobalGrid>,
    pub global_decision: Decision<GlobalReason>,
    pub seconds: f64,
    /// Solves of the models' bakes that stopped at the step cap (or short of the sweep's
    /// tolerance), with the residual they reached: never used silently.
    pub unconverged: Vec<Unconverged>,
    /// The same for the global grid's coarse solves.
    pub grid_unconverged: Vec<Unconverged>,
}

/// One solve that stopped short of its tolerance. Printed as one line ([`fmt::Display`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Unconverged {
    /// The bake: a model's name, or a coarse grid window's.
    pub what: String,
    pub solution: usize,
    /// The band's name ("grey" for one solve serving every band).
    pub band: String,
    pub method: Method,
    /// Steps, or sweep passes.
    pub steps: usize,
    pub residual: f64,
    pub tolerance: f64,
}

impl fmt::Display for Unconverged {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let (what, band, j) = (&self.what, &self.band, self.solution);
        match self.method {
            Method::TimeStepping => write!(
                f,
                "{what}: B_{j} {band} stopped at the step cap after {} steps, residual {:.2e} (tolerance {:.1e})",
                self.steps, self.residual, self.tolerance
            ),
            Method::Sweep => write!(
                f,
                "{what}: B_{j} {band} stopped short of its tolerance after {} sweep passes (pass cap or float rounding), estimated error {:.2e} (tolerance {:.1e})",
                self.steps, self.residual, self.tolerance
            ),
        }
    }
}

/// The scene at `path`, or the built-in default without one, checked for what the later
/// stages need of it (the global grid's cell): what every command that takes a SCENE loads.
pub fn load_scene(path: Option<&std::path::Path>) -> Result<Scene> {
    Scene::load_checked(path, crate::global::check_grid_cell)
}

/// A model's bake refused by the memory budget, as a refusal of the key that sets its lattice
/// (`model[k].lattice` where the model sets one, else `bake.size`), with the scene file's line.
fn size_refusal(scene: &Scene, k: usize, e: Error) -> Error {
    if !matches!(e, Error::OverBudget { .. }) {
        return e;
    }
    let key = match scene.config.models.get(k).and_then(|d| d.lattice) {
        Some(_) => format!("model[{k}].lattice"),
        None => "bake.size".to_string(),
    };
    scene.locate(Error::Invalid {
        name: key,
        value: scene.models[k].bake.size.to_string(),
        why: e.to_string(),
    })
}

/// The coarse solves of `g` that did not converge.
pub fn grid_unconverged(g: &GlobalGrid) -> Vec<Unconverged> {
    let all = std::iter::once(&g.world).chain(g.windows.iter().map(|(_, b)| b));
    all.flat_map(|b| unconverged(&b.header.model, &b.header))
        .collect()
}

/// The solves of `header` that did not converge; `what` names the bake.
pub fn unconverged(what: &str, header: &crate::bake::BakeHeader) -> Vec<Unconverged> {
    header
        .stats
        .iter()
        .filter(|s| !s.converged)
        .map(|s| Unconverged {
            what: what.to_string(),
            solution: s.solution,
            band: header
                .bands
                .get(s.band)
                .map_or("grey".to_string(), |b| b.name.clone()),
            method: header.solver.method,
            steps: s.steps,
            residual: s.residual,
            tolerance: match header.solver.method {
                Method::TimeStepping => header.solver.tolerance,
                Method::Sweep => header.solver.sweep_tolerance,
            },
        })
        .collect()
}

/// Whether the scene's frames use baked light at all.
pub fn needs_bakes(scene: &Scene) -> bool {
    scene.config.lighting.ambient > 0.0 || scene.config.lighting.indirect > 0.0
}

/// Finds or bakes (with `runner`) what the scene's frames under the suns of `reach` need;
/// `on_unit(label, done, total)` reports progress ("global grid" for the coarse solves,
/// "compress NAME").
pub fn scene_bakes(
    scene: &Scene,
    reach: &Reach,
    cache: &Cache,
    runner: &mut dyn JobRunner,
    on_unit: &mut dyn FnMut(&str, usize, usize),
) -> Result<SceneBakes> {
    let t = Instant::now();
    let mut global_decision = decide(scene);
    if !needs_bakes(scene) {
        if global_decision.used {
            global_decision = Decision::new(
                false,
                GlobalReason::NoBakedLight(Box::new(global_decision.reason)),
            );
        }
        return Ok(SceneBakes {
            inputs: Vec::new(),
            bakes: scene.models.iter().map(|_| None).collect(),
            compression: None,
            global: None,
            global_decision,
            seconds: t.elapsed().as_secs_f64(),
            unconverged: Vec::new(),
            grid_unconverged: Vec::new(),
        });
    }
    let inputs: Vec<BakeInput> = scene
        .models
        .iter()
        .enumerate()
        .map(|(k, m)| plain::model_input(m).map_err(|e| size_refusal(scene, k, e)))
        .collect::<Result<_>>()?;
    let want: Vec<Vec<usize>> = reach
        .per_model(scene)
        .iter()
        .map(|r| r.solutions())
        .collect();
    let m = models::model_bakes(scene, &inputs, &want, cache, runner, on_unit)?;
    let global = if global_decision.used {
        Some(coarse::build(
            scene,
            &inputs,
            &reach.coarse(scene),
            cache,
            runner,
            on_unit,
        )?)
    } else {
        None
    };
    let mut late = Vec::new();
    for (model, b) in scene.models.iter().zip(&m.bakes) {
        if let Some(b) = b {
            late.extend(unconverged(&model.name, b.bake.header()));
        }
    }
    let grid_late = global.as_ref().map(grid_unconverged).unwrap_or_default();
    Ok(SceneBakes {
        inputs,
        bakes: m.bakes,
        compression: Some(m.compression),
        global,
        global_decision,
        seconds: t.elapsed().as_secs_f64(),
        unconverged: late,
        grid_unconverged: grid_late,
    })
}
