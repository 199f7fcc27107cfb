//! The coarse global grid (the paper's section 3.2): a world-space LB lattice over the whole
//! forest whose solution scales each fragment's baked indirect light for plant-plant occlusion.
//!
//! Scale factor. For a fragment of instance i at world position x and the frame's blend of
//! coarse base solutions C (sun: three, ambient: B_0),
//!   S(x) = (C_forest(x) + eps) / (C_alone_i(x) + eps),
//! where C_alone_i is the coarse solution of instance i standing alone, on the same world cells.
//! The instance's fine bake already holds its self-occlusion; C_forest holds self plus
//! neighbours; their ratio keeps only what the neighbours take away (or add), so nothing is
//! counted twice, and an isolated instance gets S = 1 exactly. C_alone_i is solved on a window
//! of the world grid around the instance (its bounds plus two nodes): with empty nodes around,
//! the window's fixed boundary is exactly what the world grid would deliver there.
//! Coarse solves use luminance optics (the paper's choice) and store total density (the ratio
//! scales the light arriving at a plant, beam and scattered alike). Wood counts as leaf area.

pub mod density;

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{DMat4, DVec3};

use crate::bake::jobs::{Job, JobRunner};
use crate::bake::{key, Bake, BakeInput, Quantity};
use crate::config::BakeSettings;
use crate::error::{Error, Result};
use crate::lattice::grid::Dims;
use crate::scene::optics::Band;
use crate::scene::Scene;
use density::{deposit, leaf_points, to_density};

/// The world lattice: node (0, 0, 0) at `origin`, cubic cells of `cell` metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldGrid {
    pub origin: DVec3,
    pub cell: f64,
    pub dims: Dims,
}

/// A box of nodes of the world grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region {
    pub offset: [usize; 3],
    pub dims: Dims,
}

/// Regularisers of the scale factor S, in coarse density: they keep S finite where the instance
/// alone is dark. The sky's is 18 times the sun's because B_0 under open sky has density 18
/// (every moving direction at 1) where a unit sun beam has about 1.
pub const SCALE_EPS_SUN: f32 = 1e-3;
pub const SCALE_EPS_SKY: f32 = 18e-3;
/// S is clamped to [0, SCALE_MAX]: neighbours may brighten a fragment (light they scatter
/// towards it) but never by more than this factor, which bounds the damage of a coarse cell
/// that sees a neighbour's leaves as its own.
pub const SCALE_MAX: f32 = 2.0;

/// Empty nodes around matter: trilinear splats reach one node out, and boundary nodes hold no
/// matter.
const PAD: usize = 2;

impl WorldGrid {
    /// Cells of `cell` metres over `bounds`.
    pub fn fit(bounds: (DVec3, DVec3), cell: f64) -> Result<Self> {
        let (lo, hi) = bounds;
        let ext = hi - lo;
        let n = |e: f64| (e / cell).ceil() as usize + 1 + 2 * PAD;
        let dims = Dims::new(n(ext.x), n(ext.y), n(ext.z))?;
        if dims.nodes() > 64 << 20 {
            return Err(Error::invalid(
                "lighting.grid_cell",
                cell,
                &format!(
                    "gives {}x{}x{} nodes; use larger cells",
                    dims.nx, dims.ny, dims.nz
                ),
            ));
        }
        Ok(WorldGrid {
            origin: lo - DVec3::splat(PAD as f64 * cell),
            cell,
            dims,
        })
    }

    pub fn world_to_lattice(&self) -> DMat4 {
        DMat4::from_scale(DVec3::splat(1.0 / self.cell)) * DMat4::from_translation(-self.origin)
    }

    pub fn whole(&self) -> Region {
        Region {
            offset: [0; 3],
            dims: self.dims,
        }
    }

    /// The nodes around world box `b`, grown by the padding, clipped to the grid.
    pub fn window(&self, b: (DVec3, DVec3)) -> Result<Region> {
        let m = self.world_to_lattice();
        let (lo, hi) = (m.transform_point3(b.0), m.transform_point3(b.1));
        let d = self.dims.as_array();
        let mut off = [0; 3];
        let mut ext = [0; 3];
        for a in 0..3 {
            let l = (lo[a].floor() as i64 - PAD as i64).max(0) as usize;
            let h = ((hi[a].ceil() as i64 + PAD as i64) as usize).min(d[a] - 1);
            off[a] = l;
            ext[a] = h - l + 1;
        }
        Ok(Region {
            offset: off,
            dims: Dims::new(ext[0], ext[1], ext[2])?,
        })
    }

    /// World to lattice coordinates of region `r`.
    pub fn region_to_lattice(&self, r: &Region) -> DMat4 {
        DMat4::from_translation(-DVec3::new(
            r.offset[0] as f64,
            r.offset[1] as f64,
            r.offset[2] as f64,
        )) * self.world_to_lattice()
    }
}

/// Luminance optics (Rec. 709 weights over the red, green and blue bands; the mean of the
/// bands when they are named otherwise).
pub fn luminance_band(bands: &[Band]) -> Band {
    let w = |n: &str| match n {
        "red" => Some(0.2126),
        "green" => Some(0.7152),
        "blue" => Some(0.0722),
        _ => None,
    };
    let named: Vec<(f64, &Band)> = bands
        .iter()
        .filter_map(|b| w(&b.name).map(|x| (x, b)))
        .collect();
    let set: Vec<(f64, &Band)> = if named.len() == 3 {
        named
    } else {
        bands
            .iter()
            .map(|b| (1.0 / bands.len() as f64, b))
            .collect()
    };
    let total: f64 = set.iter().map(|s| s.0).sum();
    Band {
        name: "luminance".into(),
        nm: [400.0, 700.0],
        reflectance: set.iter().map(|(w, b)| w * b.reflectance).sum::<f64>() / total,
        transmittance: set.iter().map(|(w, b)| w * b.transmittance).sum::<f64>() / total,
    }
}

/// The default cell: an eighth of the median instance height (about 1 m for a 8 m tree), but
/// at most 256 cells along the forest's longest edge.
pub fn default_cell(scene: &Scene) -> f64 {
    let mut h: Vec<f64> = scene
        .instances
        .iter()
        .map(|i| {
            let (lo, hi) = scene.instance_bounds(i);
            hi.z - lo.z
        })
        .collect();
    h.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let (lo, hi) = scene.bounds();
    (h[h.len() / 2] / 8.0).max((hi - lo).max_element() / 256.0)
}

/// Whether a scene needs the grid, and why.
pub fn decide(scene: &Scene) -> (bool, String) {
    if let Some(on) = scene.config.lighting.global {
        return (on, format!("[lighting] global = {on}"));
    }
    if scene.instances.len() < 2 {
        return (
            false,
            "a single instance: nothing else to occlude it".into(),
        );
    }
    // Two instances can shade each other when the gap between their footprints is less than
    // the taller one's height (a shadow at 45 degrees of elevation reaches that far).
    let fp: Vec<(DVec3, f64, f64)> = scene
        .instances
        .iter()
        .map(|i| {
            let (lo, hi) = scene.instance_bounds(i);
            let c = (lo + hi) * 0.5;
            (c, 0.5 * (hi - lo).truncate().length(), hi.z - lo.z)
        })
        .collect();
    let mut pairs = 0usize;
    for a in 0..fp.len() {
        for b in a + 1..fp.len() {
            let gap = (fp[a].0 - fp[b].0).truncate().length() - fp[a].1 - fp[b].1;
            if gap < fp[a].2.max(fp[b].2) {
                pairs += 1;
            }
        }
    }
    if pairs == 0 {
        (
            false,
            format!(
                "{} instances, all too far apart to shade each other",
                fp.len()
            ),
        )
    } else {
        (
            true,
            format!("{pairs} pair(s) of instances close enough to shade each other"),
        )
    }
}

/// The solved grid: the forest's solutions on the world grid, and each instance's own.
pub struct GlobalGrid {
    pub grid: WorldGrid,
    pub nu: Vec<f32>,
    pub world: Bake,
    /// Per scene instance: its window and its coarse solutions standing alone.
    pub alone: Vec<(Region, Bake)>,
    pub seconds: f64,
    /// Solves run now (0 when everything came from the cache).
    pub solves: usize,
}

fn coarse_settings(scene: &Scene, dims: Dims) -> BakeSettings {
    BakeSettings {
        size: dims.nx.max(dims.ny).max(dims.nz),
        ambient: true,
        bands: vec![luminance_band(&scene.config.bake.bands)],
        solver: scene.config.bake.solver.clone(),
    }
}

/// The grid's layout and its coarse problems: the forest's, then each instance's alone.
pub struct Layout {
    pub grid: WorldGrid,
    pub nu: Vec<f32>,
    pub regions: Vec<Region>,
    /// Coarse problems and their cache paths: forest first, then one per scene instance.
    pub problems: Vec<(BakeInput, BakeSettings, PathBuf)>,
    /// Per problem, its bake when [`Layout::missing`] found it in the cache.
    found: Vec<Option<Bake>>,
}

/// Builds the density of the forest and of every instance alone (cheap: a few splats per
/// fine node), and names each coarse bake's place in the cache. `inputs` are the models' fine
/// lattices (bake::cache::model_input), in scene order.
pub fn layout(scene: &Scene, inputs: &[BakeInput], cache: &Path) -> Result<Layout> {
    let cell = scene
        .config
        .lighting
        .grid_cell
        .unwrap_or_else(|| default_cell(scene));
    let grid = WorldGrid::fit(scene.bounds(), cell)?;
    let points: Vec<_> = inputs.iter().map(leaf_points).collect();
    let mut area = vec![0.0f64; grid.dims.nodes()];
    let whole = grid.whole();
    for i in &scene.instances {
        deposit(
            &grid,
            &whole,
            &points[i.model],
            i.to_world(),
            i.scale,
            &mut area,
        );
    }
    let nu = to_density(&area, grid.cell);
    let problem = |name: String, dims: Dims, nu: Vec<f32>, m: DMat4| {
        let input = BakeInput {
            model: name,
            dims,
            nu,
            wood_share: None,
            model_to_lattice: m.as_mat4(),
        };
        let s = coarse_settings(scene, dims);
        let path = cache.join(format!("coarse-total-{:016x}.bake", key(&input, &s)));
        (input, s, path)
    };
    let mut problems = vec![problem(
        "coarse:forest".into(),
        grid.dims,
        nu.clone(),
        grid.world_to_lattice(),
    )];
    let mut regions = Vec::new();
    for (k, i) in scene.instances.iter().enumerate() {
        let r = grid.window(scene.instance_bounds(i))?;
        let mut a = vec![0.0f64; r.dims.nodes()];
        deposit(&grid, &r, &points[i.model], i.to_world(), i.scale, &mut a);
        problems.push(problem(
            format!("coarse:instance {k}"),
            r.dims,
            to_density(&a, grid.cell),
            grid.region_to_lattice(&r),
        ));
        regions.push(r);
    }
    Ok(Layout {
        grid,
        nu,
        regions,
        found: problems.iter().map(|_| None).collect(),
        problems,
    })
}

fn usable(path: &Path, input: &BakeInput, s: &BakeSettings) -> Option<Bake> {
    Bake::load_expecting(path, input, s)
        .ok()
        .filter(|b| b.header.quantity == "total density")
}

impl Layout {
    /// Jobs for the coarse bakes missing from the cache (those present are kept, read once).
    pub fn missing(&mut self) -> Vec<Job> {
        let mut jobs = Vec::new();
        for ((i, s, p), found) in self.problems.iter().zip(&mut self.found) {
            *found = usable(p, i, s);
            if found.is_none() {
                jobs.push(Job {
                    label: "global grid".into(),
                    input: i.clone(),
                    settings: s.clone(),
                    quantity: Quantity::Total,
                    path: p.clone(),
                });
            }
        }
        jobs
    }

    /// Every coarse bake: those found by [`Layout::missing`], the rest read from the cache
    /// (where the missing jobs have written them).
    pub fn load(self, seconds: f64, solves: usize) -> Result<GlobalGrid> {
        let mut bakes = Vec::new();
        for ((i, s, p), found) in self.problems.iter().zip(self.found) {
            let b = match found {
                Some(b) => b,
                None => usable(p, i, s).ok_or_else(|| {
                    Error::bad_file(p, "coarse bake missing or unusable after baking (is the cache shared by all ranks?)")
                })?,
            };
            bakes.push(b);
        }
        let mut bakes = bakes.into_iter();
        let world = bakes.next().expect("the forest's bake");
        Ok(GlobalGrid {
            grid: self.grid,
            nu: self.nu,
            world,
            alone: self.regions.into_iter().zip(bakes).collect(),
            seconds,
            solves,
        })
    }
}

/// Builds the density and bakes (with `runner`) or loads the forest's and every instance's
/// coarse solutions; `inputs` as for [`layout`].
pub fn build(
    scene: &Scene,
    inputs: &[BakeInput],
    cache: &Path,
    runner: &mut dyn JobRunner,
    on_unit: &mut dyn FnMut(&str, usize, usize),
) -> Result<GlobalGrid> {
    let t = Instant::now();
    let mut layout = layout(scene, inputs, cache)?;
    let jobs = layout.missing();
    runner.run(&jobs, on_unit)?;
    let solves = jobs.iter().map(|j| j.units().len()).sum();
    layout.load(t.elapsed().as_secs_f64(), solves)
}
