//! What `forestcl scene check` reports: models and their sizes, instances, lattice memory, and
//! warnings about things a user probably did not mean.

use serde::Serialize;

use super::bake_plan::{bake_plan, BakePlan};
use crate::bake::plan;
use crate::pipeline::Reach;
use crate::scene::obj::UpAxis;
use crate::scene::Scene;
use crate::voxels::voxelize::LatticeFrame;

#[derive(Clone, Debug, Serialize)]
pub struct ModelSummary {
    pub name: String,
    pub source: String,
    pub triangles: usize,
    pub leaf_triangles: usize,
    pub height_m: f64,
    /// Leaf optics: a built-in set's name, "scene bands", or "area-weighted" for several.
    pub optics: String,
    pub lattice: [usize; 3],
    pub cell_m: f64,
    pub instances: usize,
    /// Size of its bake (all planned base solutions and bands, f32).
    pub bake_bytes: u64,
    /// Device memory of one solve (19 directions, density, wood share, sampled density).
    pub solve_bytes: u64,
    /// What baking it for everything the scene's suns reach costs, against a full bake.
    pub plan: BakePlan,
}

#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub source: String,
    pub models: Vec<ModelSummary>,
    pub instances: usize,
    pub instanced_triangles: u64,
    pub bounds_min: [f64; 3],
    pub bounds_max: [f64; 3],
    pub sun_above_horizon: bool,
    /// Whether renders use the coarse global grid, and why.
    pub global_grid: bool,
    pub global_reason: String,
    /// The grid's predicted cost (when it is used): cells, solves, seconds, cache bytes.
    pub global_cost: Option<crate::global::GridCost>,
    /// The same for a `render` of the scene's `[sun]` alone (what a first render pays).
    pub global_render_cost: Option<crate::global::GridCost>,
    /// The memory budget (bytes) everything the scene sizes is checked against, and the
    /// largest single estimate among them.
    pub memory_budget: u64,
    pub memory_largest: u64,
    /// Whether the bakes will be compressed on the device, and why.
    pub compression: bool,
    pub compression_reason: String,
    /// The bakes' solves over all models against a full bake's: the fraction left out.
    pub solves: usize,
    pub solves_all: usize,
    pub warnings: Vec<String>,
}

/// Stems closer than this are flagged as likely duplicates: nearer than the radii of any two
/// real trunks (dense sapling plots have neighbours 0.2 m apart).
const CLOSE_M: f64 = 0.05;

pub fn summarize(scene: &Scene) -> crate::error::Result<Summary> {
    let cfg = &scene.config;
    let p = plan(&cfg.bake);
    let mut warnings = scene.warnings.clone();
    let mut models = Vec::new();
    let reach = Reach::Scene.per_model(scene);
    for (k, m) in scene.models.iter().enumerate() {
        let def = &cfg.models[k];
        let frame = LatticeFrame::fit(m.bounds, m.bake.size, 1)?;
        let d = frame.dims;
        let count = scene.instances.iter().filter(|i| i.model == k).count();
        let leaf: usize = m
            .geometry
            .materials
            .iter()
            .filter(|i| i.leaf)
            .map(|i| i.triangles)
            .sum();
        if count == 0 {
            warnings.push(format!(
                "model {:?} is not used by any instance or forest",
                m.name
            ));
        }
        warnings.extend(m.geometry.warnings(&m.name));
        let bake_bytes = p.bytes(d.nodes()) as u64;
        if bake_bytes > 2 << 30 {
            warnings.push(format!(
                "model {:?}: its bake needs {:.1} GB; a smaller lattice (model.lattice) or compression would help",
                m.name,
                bake_bytes as f64 / 1e9
            ));
        }
        models.push(ModelSummary {
            name: m.name.clone(),
            source: match (&def.obj, &def.preset) {
                (Some(o), _) => o.display().to_string(),
                (_, Some(pr)) => format!("preset {pr}, seed {}", def.seed),
                _ => String::new(),
            },
            triangles: m.geometry.mesh.triangles.len(),
            leaf_triangles: leaf,
            height_m: m.bounds.1.z - m.bounds.0.z,
            optics: match (&def.optics, def.material_optics.is_empty()) {
                (_, false) => "area-weighted".into(),
                (Some(o), true) => o.clone(),
                (None, true) => "scene bands".into(),
            },
            lattice: d.as_array(),
            cell_m: frame.lambda,
            instances: count,
            bake_bytes,
            solve_bytes: m.bake.solver.device_bytes(d) as u64,
            plan: bake_plan(&m.bake, d, &reach[k]),
        });
    }
    let instanced_triangles = scene
        .instances
        .iter()
        .map(|i| scene.models[i.model].geometry.mesh.triangles.len() as u64)
        .sum();
    warnings.extend(below_ground(scene));
    let close = close_pairs(scene);
    if let Some((a, b, dist)) = close.first() {
        warnings.push(format!(
            "{} pair(s) of stems closer than {CLOSE_M} m, e.g. {} and {} ({dist:.2} m apart): duplicates?",
            close.len(),
            scene.instances[*a].origin,
            scene.instances[*b].origin
        ));
    }
    let sun_up = cfg.sun.elevation > 0.0;
    if !sun_up {
        warnings
            .push("the sun is at or below the horizon: no direct light, so no shadow rays".into());
    }
    if cfg.lighting.ambient == 0.0 && cfg.lighting.indirect == 0.0 {
        warnings.push("lighting.ambient and lighting.indirect are 0: no bakes are needed".into());
    }
    let (lo, hi) = scene.bounds();
    if let Some(cam) = &cfg.camera {
        let c = glam::DVec3::from(cam.position);
        if let Some(i) = scene.instances.iter().find(|i| {
            let (l, h) = scene.instance_bounds(i);
            c.cmpge(l).all() && c.cmple(h).all()
        }) {
            warnings.push(format!("the camera is inside the bounds of {}", i.origin));
        }
    }
    let global = crate::global::decide(scene);
    // The scene's whole path (`bake SCENE`) and a render of its [sun] alone.
    let sun = (cfg.sun.azimuth, cfg.sun.elevation);
    let (global_cost, global_render_cost) = match global.used {
        true => {
            let path = crate::pipeline::Reach::Scene.coarse(scene);
            let render = crate::pipeline::Reach::Suns(vec![sun]).coarse(scene);
            let mut c = crate::global::predict_each(scene, &[&path, &render])?.into_iter();
            (c.next(), c.next())
        }
        false => (None, None),
    };
    if let Some(g) = global_cost.as_ref().filter(|g| g.seconds > 600.0) {
        warnings.push(format!(
            "the global grid is predicted to take about {:.0} min ({} solves): larger cells (lighting.grid_cell) or lighting.global = false",
            g.seconds / 60.0,
            g.solves
        ));
    }
    let budget = crate::budget::Budget::current()?;
    let largest = models
        .iter()
        .map(|m| m.bake_bytes + m.solve_bytes)
        .chain(global_cost.as_ref().map(|g| g.memory_bytes))
        .max()
        .unwrap_or(0);
    if largest as f64 > budget.bytes as f64 {
        warnings.push(format!(
            "the largest allocation ({}) exceeds the memory budget ({}): renders will refuse it",
            crate::budget::gb(largest as f64),
            crate::budget::gb(budget.bytes as f64)
        ));
    }
    let raw: u64 = models.iter().map(|m| m.bake_bytes).sum();
    let compression = crate::compress::budget::describe(raw as usize, &cfg.compression);
    Ok(Summary {
        solves: models.iter().map(|m| m.plan.solves).sum(),
        solves_all: models.iter().map(|m| m.plan.solves_all).sum(),
        compression: compression.used,
        compression_reason: compression.to_string(),
        global_grid: global.used,
        global_reason: global.to_string(),
        global_cost,
        global_render_cost,
        memory_budget: budget.bytes,
        memory_largest: largest,
        source: scene.source.clone(),
        models,
        instances: scene.instances.len(),
        instanced_triangles,
        bounds_min: lo.to_array(),
        bounds_max: hi.to_array(),
        sun_above_horizon: sun_up,
        warnings,
    })
}

/// Instances reaching more than half a metre below the ground, counted per model, with the up
/// axis that would stand an OBJ model upright when the other one is the likely cause.
fn below_ground(scene: &Scene) -> Vec<String> {
    let mut out = Vec::new();
    for (k, m) in scene.models.iter().enumerate() {
        let deepest = scene
            .instances
            .iter()
            .filter(|i| i.model == k)
            .map(|i| (scene.instance_bounds(i).0.z, i))
            .filter(|(z, _)| *z < -0.5)
            .collect::<Vec<_>>();
        let Some((z, first)) = deepest
            .iter()
            .min_by(|a, b| a.0.partial_cmp(&b.0).unwrap())
            .copied()
        else {
            continue;
        };
        let def = &scene.config.models[k];
        // Loaded y-up, the file's y is our z and its z our -y; loaded z-up, the reverse.
        let (lo, hi) = m.bounds;
        let (other, other_lo) = match def.up {
            UpAxis::Y => ("z", -hi.y),
            UpAxis::Z => ("y", lo.y),
        };
        let hint =
            if def.obj.is_some() && other_lo * first.scale > -0.5 && lo.z * first.scale < -0.5 {
                format!("; the model may be {other}-up: try up = \"{other}\" in its [[model]]")
            } else {
                String::new()
            };
        out.push(format!(
            "model {:?}: {} instance(s) reach below the ground, {} by {:.2} m{hint}",
            m.name,
            deepest.len(),
            first.origin,
            -z
        ));
    }
    out
}

/// Pairs of instances whose bases are closer than [`CLOSE_M`] horizontally, by a grid hash.
fn close_pairs(scene: &Scene) -> Vec<(usize, usize, f64)> {
    use std::collections::HashMap;
    let key = |x: f64| (x / CLOSE_M).floor() as i64;
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (k, i) in scene.instances.iter().enumerate() {
        grid.entry((key(i.position.x), key(i.position.y)))
            .or_default()
            .push(k);
    }
    let mut out = Vec::new();
    for (k, i) in scene.instances.iter().enumerate() {
        let (gx, gy) = (key(i.position.x), key(i.position.y));
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in grid.get(&(gx + dx, gy + dy)).into_iter().flatten() {
                    let d = (i.position - scene.instances[j].position)
                        .truncate()
                        .length();
                    if j > k && d < CLOSE_M {
                        out.push((k, j, d));
                    }
                }
            }
        }
    }
    out.sort_by_key(|&(a, b, _)| (a, b));
    out
}
