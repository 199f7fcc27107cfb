//! The bake plan `scene check` prints: per model, the base solutions the scene's suns reach
//! (pipeline::reach) and those left out with the reason, and what baking them costs (solves,
//! seconds, device and cache bytes) against baking every one.

use serde::Serialize;

use crate::bake::cost::seconds_per_solve;
use crate::bake::plan;
use crate::config::BakeSettings;
use crate::lattice::grid::Dims;
use crate::pipeline::reach::{ModelReach, Why};

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Base {
    pub solution: usize,
    pub why: Why,
}

/// One model's plan and its cost, with the cost of a full bake beside it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BakePlan {
    pub kept: Vec<Base>,
    pub left_out: Vec<Base>,
    pub bands: usize,
    pub solves: usize,
    pub solves_all: usize,
    pub seconds: f64,
    pub seconds_all: f64,
    /// The bake's bytes on the device (uncompressed) and in the cache.
    pub bytes: u64,
    pub bytes_all: u64,
}

/// The plan of a model with `settings` on lattice `d` for the base solutions `reach` keeps.
pub fn bake_plan(settings: &BakeSettings, d: Dims, reach: &ModelReach) -> BakePlan {
    let all = plan(settings);
    let kept_plan = all.clone().only(&reach.solutions());
    let base = |&(solution, why): &(usize, Why)| Base { solution, why };
    // B_0 left out by `[bake] ambient = false` is not part of either plan.
    let (solves, solves_all) = (kept_plan.units().len(), all.units().len());
    let per = seconds_per_solve(d, settings.solver.method);
    BakePlan {
        kept: reach.kept.iter().map(base).collect(),
        left_out: reach.left_out.iter().map(base).collect(),
        bands: all.bands,
        solves,
        solves_all,
        seconds: solves as f64 * per,
        seconds_all: solves_all as f64 * per,
        bytes: kept_plan.bytes(d.nodes()) as u64,
        bytes_all: all.bytes(d.nodes()) as u64,
    }
}

impl BakePlan {
    /// "B_0 (ambient), B_7, B_12, B_16": the kept solutions.
    pub fn kept_list(&self) -> String {
        self.kept
            .iter()
            .map(|b| match b.why {
                Why::Ambient => format!("B_{} (ambient)", b.solution),
                _ => format!("B_{}", b.solution),
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// "15 not selected by any instance under the suns; B_0: no ambient light".
    pub fn left_out_list(&self) -> String {
        let count = |w: Why| self.left_out.iter().filter(|b| b.why == w).count();
        let mut parts = Vec::new();
        if count(Why::NotSelected) > 0 {
            parts.push(format!(
                "{} not selected by any instance under the scene's suns",
                count(Why::NotSelected)
            ));
        }
        if count(Why::NoSunlight) > 0 {
            parts.push(format!(
                "{} with no sunlight (lighting.indirect = 0 or every sun below the horizon)",
                count(Why::NoSunlight)
            ));
        }
        if count(Why::NoAmbient) > 0 {
            parts.push("B_0: no ambient light".into());
        }
        parts.join("; ")
    }
}
