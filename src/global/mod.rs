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
//! of the world grid around the instance (its bounds plus one node): with empty nodes around,
//! the window's fixed boundary is exactly what the world grid would deliver there.
//! Coarse solves use luminance optics (the paper's choice) and store what the fine term they
//! scale holds: scattered light, B_j minus its beam ([`COARSE_QUANTITY`]). Wood counts as leaf
//! area.

pub mod density;
pub mod file;
pub mod ratio;
pub mod share;

use glam::{DMat4, DVec3};

use crate::bake::{Bake, BakeInput, Quantity};
use crate::config::{BakeSettings, Method, SolverSettings};
use crate::decision::Decision;
use crate::error::{Error, Result};
use crate::lattice::grid::Dims;
use crate::scene::optics::Band;
use crate::scene::Scene;
use density::{deposits, leaf_points, to_density};
pub use density::{Alone, Shares};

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

/// What coarse bakes store: B_0 whole, B_j (j > 0) minus its uncollided beam, like plant
/// bakes. The sun's S then divides the forest's scattered light by the instance's alone, the
/// quantity of the fine term it scales, so on cells as fine as the bake's it would give that
/// term the forest's scattered light exactly. Stored with the beam (total density), S was
/// the beam's shadowing at the fragment's own cell, blended over three lattice directions: on
/// the default glade the grid then darkened sunlight at low suns (docs/global.md).
pub const COARSE_QUANTITY: Quantity = Quantity::Scattered;

/// Regularisers of the scale factor S, in coarse density: they keep S finite where the instance
/// alone is dark. The sky's is 18 times the sun's because B_0 under open sky has density 18
/// (every moving direction at 1) where a unit sun beam has 1. The sun's S divides scattered
/// light, a tenth of that or less, yet 1e-4 moved the glade's eval by 0.001 at most.
pub const SCALE_EPS_SUN: f32 = 1e-3;
pub const SCALE_EPS_SKY: f32 = 18e-3;
/// S is clamped to [0, SCALE_MAX]: neighbours may brighten a fragment (light they scatter
/// towards it) but never by more than this factor, which bounds the damage of a coarse cell
/// that sees a neighbour's leaves as its own.
pub const SCALE_MAX: f32 = 2.0;

/// Empty nodes around the world grid's matter: trilinear splats reach one node out, and
/// boundary nodes hold no matter.
const PAD: usize = 2;
/// Nodes around an instance's bounds in its window: splats end at the bounds' enclosing nodes,
/// so one more layer is empty and can be the held boundary (light reaches it from empty
/// space, as in the world grid, and light leaving never returns).
const WINDOW_PAD: usize = 1;

/// Most cells of a global grid (a solve holds 22 floats per cell: 5.9 GB at this size).
pub const MAX_NODES: usize = 64 << 20;

/// Host bytes per cell of the world grid: leaf area (f64), density (f32) and a solve's 22
/// floats.
const BYTES_PER_CELL: u64 = 12 + 22 * 4;

/// Refuses a `[lighting] grid_cell` the scene's extent cannot hold, naming the key, when the
/// scene is loaded (pipeline::load_scene) rather than when the grid is first built.
pub fn check_grid_cell(scene: &Scene) -> Result<()> {
    if let Some(cell) = scene.config.lighting.grid_cell {
        WorldGrid::fit(scene.bounds(), cell)?;
    }
    Ok(())
}

impl WorldGrid {
    /// Cells of `cell` metres over `bounds`.
    pub fn fit(bounds: (DVec3, DVec3), cell: f64) -> Result<Self> {
        let (lo, hi) = bounds;
        let ext = hi - lo;
        // Counted in f64 first: a tiny cell over a large forest must be refused, not overflow.
        let n = |e: f64| (e / cell).ceil() + 1.0 + 2.0 * PAD as f64;
        let (nx, ny, nz) = (n(ext.x), n(ext.y), n(ext.z));
        if nx * ny * nz > MAX_NODES as f64
            || (nx * ny * nz).is_nan()
            || nx.max(ny).max(nz) > 65536.0
        {
            return Err(Error::invalid(
                "lighting.grid_cell",
                cell,
                &format!(
                    "gives {nx}x{ny}x{nz} cells over the scene, more than the {MAX_NODES} a grid may have; use larger cells"
                ),
            ));
        }
        let dims = Dims::new(nx as usize, ny as usize, nz as usize)?;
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

    /// The nodes around world box `b`, grown by the window padding, clipped to the grid, and
    /// down to the grid's bottom face: there the coarse lattices have their ground, so an
    /// instance alone stands on the same ground as the forest.
    pub fn window(&self, b: (DVec3, DVec3)) -> Result<Region> {
        let m = self.world_to_lattice();
        let (lo, hi) = (m.transform_point3(b.0), m.transform_point3(b.1));
        let d = self.dims.as_array();
        let mut off = [0; 3];
        let mut ext = [0; 3];
        for a in 0..3 {
            let l = match a {
                2 => 0,
                _ => (lo[a].floor() as i64 - WINDOW_PAD as i64).max(0) as usize,
            };
            let h = ((hi[a].ceil() as i64 + WINDOW_PAD as i64) as usize).min(d[a] - 1);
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

/// Why the grid is or is not used.
#[derive(Clone, Debug, PartialEq)]
pub enum GlobalReason {
    /// `[lighting] global` says so.
    Configured(bool),
    SingleInstance,
    FarApart {
        instances: usize,
    },
    Close {
        pairs: usize,
    },
    /// Wanted for the first reason, but the frames use no baked light for it to scale.
    NoBakedLight(Box<GlobalReason>),
}

impl std::fmt::Display for GlobalReason {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            GlobalReason::Configured(on) => write!(f, "[lighting] global = {on}"),
            GlobalReason::SingleInstance => {
                write!(f, "a single instance: nothing else to occlude it")
            }
            GlobalReason::FarApart { instances } => write!(
                f,
                "{instances} instances, all too far apart to shade each other"
            ),
            GlobalReason::Close { pairs } => write!(
                f,
                "{pairs} pair(s) of instances close enough to shade each other"
            ),
            GlobalReason::NoBakedLight(first) => {
                write!(f, "{first}; left out: the frame uses no baked light")
            }
        }
    }
}

/// Whether a scene needs the grid, and why.
pub fn decide(scene: &Scene) -> Decision<GlobalReason> {
    if let Some(on) = scene.config.lighting.global {
        return Decision::new(on, GlobalReason::Configured(on));
    }
    if scene.instances.len() < 2 {
        return Decision::new(false, GlobalReason::SingleInstance);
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
    let pairs = close_pairs(&fp);
    if pairs == 0 {
        Decision::new(
            false,
            GlobalReason::FarApart {
                instances: fp.len(),
            },
        )
    } else {
        Decision::new(true, GlobalReason::Close { pairs })
    }
}

/// Pairs of footprints (centre, radius, height) closer than the taller one's height, found
/// through a hash of cells as large as the largest reach, so the count is O(n) in instances
/// for forests of similar trees rather than O(n^2).
fn close_pairs(fp: &[(DVec3, f64, f64)]) -> usize {
    let reach = fp
        .iter()
        .map(|f| 2.0 * f.1 + f.2)
        .fold(0.0f64, f64::max)
        .max(1e-9);
    let key = |c: DVec3| ((c.x / reach).floor() as i64, (c.y / reach).floor() as i64);
    let mut cells: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for (k, f) in fp.iter().enumerate() {
        cells.entry(key(f.0)).or_default().push(k);
    }
    let mut pairs = 0usize;
    for (a, f) in fp.iter().enumerate() {
        let (cx, cy) = key(f.0);
        for x in cx - 1..=cx + 1 {
            for y in cy - 1..=cy + 1 {
                for &b in cells.get(&(x, y)).into_iter().flatten() {
                    let g = &fp[b];
                    if b > a && (f.0 - g.0).truncate().length() - f.1 - g.1 < f.2.max(g.2) {
                        pairs += 1;
                    }
                }
            }
        }
    }
    pairs
}

/// The solved grid: the forest's solutions on the world grid, and the instances' alone.
pub struct GlobalGrid {
    pub grid: WorldGrid,
    pub nu: Vec<f32>,
    pub world: Bake,
    /// Per window (share::Classes): its region and its coarse solutions standing alone.
    pub windows: Vec<(Region, Bake)>,
    /// Per scene instance: the window it reads and world to that window's lattice.
    pub alone: Vec<(usize, DMat4)>,
    pub seconds: f64,
    /// Solves run now (0 when everything came from the cache).
    pub solves: usize,
}

impl GlobalGrid {
    /// Frees the coarse fields once the device holds them; headers, the density and the
    /// counts stay (what reports read afterwards).
    pub fn release_payloads(&mut self) {
        self.world.payload = Vec::new();
        for (_, b) in &mut self.windows {
            b.payload = Vec::new();
        }
    }
}

/// Coarse problems at least this large are swept, smaller ones stepped: on the small windows
/// the sweep's 20 launches a pass cost more than time stepping's work (the default scene's
/// 912 coarse solves: 13.6 s swept, 7.0 s stepped), on the forest's lattice the sweep's few
/// passes win (docs/global.md).
pub const SWEEP_FROM_NODES: usize = 100_000;

/// The solver of a coarse problem on `d` ([`SWEEP_FROM_NODES`]).
fn coarse_method(d: Dims) -> Method {
    if d.nodes() >= SWEEP_FROM_NODES {
        Method::Sweep
    } else {
        Method::TimeStepping
    }
}

fn coarse_settings(scene: &Scene, dims: Dims) -> BakeSettings {
    BakeSettings {
        size: dims.nx.max(dims.ny).max(dims.nz),
        ambient: true,
        bands: vec![luminance_band(&scene.config.bake.bands)],
        solver: SolverSettings {
            method: coarse_method(dims),
            ..scene.config.bake.solver.clone()
        },
        // The coarse lattices (forest and alone windows alike) stand on the scene's ground, in
        // luminance, at their bottom face: without it both let the whole lower sky in
        // unshaded, which squeezed every forest-over-alone sky ratio toward 1 (docs/global.md).
        ground: scene.config.ground.enabled,
        moments: false,
        ground_albedo: scene
            .config
            .ground
            .enabled
            .then(|| vec![crate::io::srgb::luminance_rgb(scene.config.ground.albedo)]),
    }
}

/// What the grid will cost, predicted from the scene alone (no voxelising, no solves), for
/// `scene check`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GridCost {
    pub cells: [usize; 3],
    pub cell_m: f64,
    /// Coarse problems: the forest and each alone window.
    pub problems: usize,
    /// Instances reading those windows.
    pub instances: usize,
    /// Solves (one per base solution) over all problems, of the solutions kept.
    pub solves: usize,
    /// Solves if every problem solved all 19.
    pub solves_all: usize,
    /// Nodes over all problems.
    pub nodes: usize,
    pub seconds: f64,
    pub cache_bytes: u64,
    pub memory_bytes: u64,
}

/// Per stepped coarse solve, on this project's 2-core reference machine with PoCL: its share
/// of a batch's launches, checks and read-backs. Fitted with [`COARSE_UPDATES_PER_SECOND`] to
/// two scenes' windows in batches of up to 64: a 2,251-tree plot's (about 2.7K nodes, 16-24
/// steps; 9,004 solves for one sun, 12.1-12.6 s for its grid, benches/grid.rs) and a 100,337-tree
/// 1 km2 landscape's (about 240 nodes, 16 steps; 401,348 solves, 92 s for its grid,
/// benches/landscape.rs).
pub const SECONDS_PER_COARSE_SOLVE: f64 = 1.5e-4;
/// Per coarse problem, whatever it solves: its layout, the staged file its job writes, and
/// merging and reading it back (about 10 s of the landscape's grid).
const SECONDS_PER_COARSE_PROBLEM: f64 = 1.1e-4;
/// Bytes per coarse problem in the grid file beside its half-float fields (its header entry,
/// global::file).
const GRID_FILE_BYTES_PER_PROBLEM: u64 = 300;
/// Node updates per second of a batch of windows stepping on that machine (19 directions, the
/// padding lanes, held faces and checks included).
pub const COARSE_UPDATES_PER_SECOND: f64 = 6.4e7;

/// Predicted seconds of one coarse solve on `d` with its [`coarse_method`].
fn coarse_seconds_per_solve(d: Dims) -> f64 {
    match coarse_method(d) {
        Method::Sweep => crate::bake::cost::seconds_per_solve(d, Method::Sweep),
        Method::TimeStepping => {
            // Steady state after about one and a half crossings of the window (16-24 steps
            // measured on windows 7-15 nodes across; checks every 8 steps).
            let steps = (3 * d.nx.max(d.ny).max(d.nz)).div_ceil(2).max(16);
            SECONDS_PER_COARSE_SOLVE + (steps * d.nodes()) as f64 / COARSE_UPDATES_PER_SECOND
        }
    }
}

/// The scene's world grid: `[lighting] grid_cell`, else the default cell.
fn scene_grid(scene: &Scene) -> Result<WorldGrid> {
    let cell = scene
        .config
        .lighting
        .grid_cell
        .unwrap_or_else(|| default_cell(scene));
    WorldGrid::fit(scene.bounds(), cell)
}

/// The grid's cost for `scene`, whether or not it is used, solving the coarse solutions
/// `keep` (Reach::coarse) of each problem.
pub fn predict(scene: &Scene, keep: &[usize]) -> Result<GridCost> {
    Ok(predict_each(scene, &[keep])?.remove(0))
}

/// [`predict`] for each of `keeps`, the windows laid out once.
pub fn predict_each(scene: &Scene, keeps: &[&[usize]]) -> Result<Vec<GridCost>> {
    let grid = scene_grid(scene)?;
    let mut dims = vec![grid.dims];
    let classes = share::classes(scene, &grid, &scene.config.lighting.alone_windows());
    for &k in &classes.reps {
        dims.push(
            grid.window(scene.instance_bounds(&scene.instances[k]))?
                .dims,
        );
    }
    // The file leaves out the layers below the ground; windows share the grid's bottom face.
    let below = file::layers_below_ground(&grid.world_to_lattice().as_mat4(), grid.dims.nz);
    let plans: Vec<_> = dims
        .iter()
        .map(|d| crate::bake::plan(&coarse_settings(scene, *d)))
        .collect();
    Ok(keeps
        .iter()
        .map(|keep| cost_of(&grid, &dims, &plans, below, keep, scene.instances.len()))
        .collect())
}

/// The cost of solving `keep` of each problem of `dims` (their full plans `plans`).
fn cost_of(
    grid: &WorldGrid,
    dims: &[Dims],
    plans: &[crate::bake::Plan],
    below: usize,
    keep: &[usize],
    instances: usize,
) -> GridCost {
    let (mut solves, mut solves_all, mut nodes, mut seconds, mut bytes) = (0, 0, 0, 0.0, 0u64);
    let mut fields = 0u64;
    for (d, all) in dims.iter().zip(plans) {
        solves_all += all.solutions.len() * all.bands;
        let p = all.clone().only(keep);
        let n = p.solutions.len() * p.bands;
        solves += n;
        nodes += d.nodes();
        seconds += n as f64 * coarse_seconds_per_solve(*d) + SECONDS_PER_COARSE_PROBLEM;
        // Half floats in one file (file.rs), the layers below the ground left out.
        let kept = d.nx * d.ny * (d.nz - below.min(d.nz - 1));
        bytes += p.bytes(kept) as u64 / 2 + GRID_FILE_BYTES_PER_PROBLEM;
        fields += p.bytes(d.nodes()) as u64;
    }
    GridCost {
        cells: grid.dims.as_array(),
        cell_m: grid.cell,
        problems: dims.len(),
        instances,
        solves,
        solves_all,
        nodes,
        seconds,
        cache_bytes: bytes,
        // The fields in f32 on the host while they load.
        memory_bytes: BYTES_PER_CELL * grid.dims.nodes() as u64 + fields,
    }
}

/// The grid's layout and its coarse problems: the forest's, then each window's alone.
pub struct Layout {
    pub grid: WorldGrid,
    pub nu: Vec<f32>,
    /// Per window (class of instances).
    pub regions: Vec<Region>,
    /// Per scene instance: its window and world to that window's lattice.
    pub alone: Vec<(usize, DMat4)>,
    /// Coarse problems: forest first, then one per window.
    pub problems: Vec<(BakeInput, BakeSettings)>,
}

/// Leaf points are merged into cubes of 1/8 of a cell (at the model's largest instance scale):
/// where a coarse cell spans tens of fine nodes, splatting each of them cost a 100,000-tree
/// landscape about 25 s of its 133 s grid. On the 2,251-tree plot at 3 m cells merging moved
/// the instances' mean ratios by 0.8 % at worst; at its default 1.08 m it merges nothing
/// (docs/global.md).
const MERGE_PER_CELL: f64 = 8.0;

/// Each model's leaf points, merged for cells of `cell` metres ([`MERGE_PER_CELL`]).
fn merged_points(scene: &Scene, inputs: &[BakeInput], cell: f64) -> Vec<density::LeafPoints> {
    inputs
        .iter()
        .enumerate()
        .map(|(m, input)| {
            let scale = scene
                .instances
                .iter()
                .filter(|i| i.model == m)
                .map(|i| i.scale)
                .fold(0.0f64, f64::max);
            let fine = leaf_points(input);
            match scale > 0.0 {
                true => fine.merged(cell / (MERGE_PER_CELL * scale)),
                false => fine,
            }
        })
        .collect()
}

/// Adds window `r`'s leaf area `a` to the whole grid's `area`.
fn add_region(grid: &WorldGrid, r: &Region, a: &[f64], area: &mut [f64]) {
    let (g, d) = (grid.dims, r.dims);
    for z in 0..d.nz {
        for y in 0..d.ny {
            let row = g.index(r.offset[0], r.offset[1] + y, r.offset[2] + z);
            let src = d.index(0, y, z);
            for (o, v) in area[row..row + d.nx].iter_mut().zip(&a[src..src + d.nx]) {
                *o += v;
            }
        }
    }
}

/// Builds the density of the forest and of every instance alone (cheap: a few splats per
/// fine node). `inputs` are the models' fine lattices (pipeline::plain::model_input), in
/// scene order.
pub fn layout(scene: &Scene, inputs: &[BakeInput]) -> Result<Layout> {
    layout_shared(scene, inputs, &mut Alone)
}

/// [`layout`], its instance splats shared out by `shares`.
pub fn layout_shared(
    scene: &Scene,
    inputs: &[BakeInput],
    shares: &mut dyn Shares,
) -> Result<Layout> {
    let grid = scene_grid(scene)?;
    let cell = grid.cell;
    crate::budget::check(
        &format!(
            "the global grid of {}x{}x{} cells of {cell} m",
            grid.dims.nx, grid.dims.ny, grid.dims.nz
        ),
        (BYTES_PER_CELL * grid.dims.nodes() as u64) as f64,
        "use larger cells (lighting.grid_cell) or turn the grid off (lighting.global = false)",
    )?;
    let points = merged_points(scene, inputs, cell);
    let problem = |name: String, dims: Dims, nu: Vec<f32>, m: DMat4| {
        let input = BakeInput {
            model: name,
            dims,
            nu,
            wood_share: None,
            model_to_lattice: m.as_mat4(),
        };
        let s = coarse_settings(scene, dims);
        (input, s)
    };
    // The forest is the sum of the instances' windows: the same splats as depositing each
    // instance on the whole grid.
    let deposits = deposits(scene, &grid, &points, shares)?;
    let mut area = vec![0.0f64; grid.dims.nodes()];
    for (r, a) in &deposits {
        add_region(&grid, r, a, &mut area);
    }
    let nu = to_density(&area, grid.cell);
    let mut problems = vec![problem(
        "coarse:forest".into(),
        grid.dims,
        nu.clone(),
        grid.world_to_lattice(),
    )];
    let classes = share::classes(scene, &grid, &scene.config.lighting.alone_windows());
    let mut regions = Vec::new();
    let mut w2l = Vec::new();
    for &k in &classes.reps {
        let (r, a) = &deposits[k];
        let m = grid.region_to_lattice(r);
        problems.push(problem(
            format!("coarse:instance {k}"),
            r.dims,
            to_density(a, grid.cell),
            m,
        ));
        regions.push(*r);
        w2l.push(m);
    }
    let alone = classes
        .of
        .iter()
        .copied()
        .zip(classes.lookups(scene, &w2l))
        .collect();
    Ok(Layout {
        grid,
        nu,
        regions,
        alone,
        problems,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hashed_close_pairs_match_all_pairs() {
        let mut g = crate::random::SplitMix64(3);
        let fp: Vec<(DVec3, f64, f64)> = (0..400)
            .map(|_| {
                let c = DVec3::new(g.uniform() * 300.0, g.uniform() * 200.0, 0.0);
                (c, 0.5 + 3.0 * g.uniform(), 2.0 + 12.0 * g.uniform())
            })
            .collect();
        let mut brute = 0;
        for a in 0..fp.len() {
            for b in a + 1..fp.len() {
                let gap = (fp[a].0 - fp[b].0).truncate().length() - fp[a].1 - fp[b].1;
                brute += (gap < fp[a].2.max(fp[b].2)) as usize;
            }
        }
        assert!(brute > 0);
        assert_eq!(close_pairs(&fp), brute);
    }
}
