//! Baking a plant model: the base solutions B_0..B_18 per band, stored as the quantity a
//! fragment samples at run time.
//!
//! Stored quantity ("scattered density"): for B_j (j = 1..18), the sampled density (sum of the
//! moving f_i, plus f_0 under `seed`) minus the uncollided beam along c_j. The renderer adds
//! direct sunlight itself with shadow rays, so keeping the unscattered beam here would count it
//! twice (docs/lighting-model.md, defect 5). For B_0 (ambient) the whole density is kept: no other term carries
//! skylight. Tiny negative differences from f32 rounding are clamped to 0.
//!
//! With `[bake] moments`, each unit also stores its flux vector (minus the beam's), in slots
//! after the densities (BakeHeader::slots). Over a ground (`[ground]`, `[bake] ground`) the
//! lattice's bottom face reflects (lattice::grid::Boundary::Ground).
//!
//! Cells holding leaves and wood: each interaction meets wood with the node's wood share and
//! scatters by bark's phase function, otherwise by the leaf's (solve::problem::Mixture).
//!
//! Left out when not needed: B_0 when `[bake] ambient = false`; all but one band when the optics
//! are grey.

pub mod batch;
pub mod cost;
pub mod file;
pub mod ground;
pub mod jobs;
pub mod preview;

use std::path::Path;
use std::time::Instant;

use glam::Mat4;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

pub use file::{BakeHeader, SolveStat};

use crate::config::BakeSettings;
use crate::error::{Error, Result};
use crate::lattice::d3q19::{C, Q};
use crate::lattice::grid::{Boundary, Dims};
use crate::lattice::omega::Omega;
use crate::scene::optics::bark_medium;
use crate::solve::problem::Problem;
use crate::solve::steady::{SteadySolver, SteadyState};

/// What a bake needs of a model: its lattice density and where the lattice sits.
#[derive(Clone, Debug)]
pub struct BakeInput {
    pub model: String,
    pub dims: Dims,
    pub nu: Vec<f32>,
    /// Per node, the share of interactions with wood (bark optics); None: leaves only.
    pub wood_share: Option<Vec<f32>>,
    pub model_to_lattice: Mat4,
}

impl BakeInput {
    /// The built-in test crown (voxels::builtin) on an n^3 lattice.
    pub fn crown(n: usize) -> Self {
        let (dims, nu) = crate::voxels::builtin::builtin_crown(n);
        BakeInput {
            model: "builtin:crown".into(),
            dims,
            nu,
            wood_share: None,
            model_to_lattice: Mat4::IDENTITY,
        }
    }

    /// An empty lattice (nothing but the boundary's light): the exact cases of the tests.
    pub fn empty(dims: Dims) -> Self {
        BakeInput {
            model: "empty".into(),
            dims,
            nu: vec![0.0; dims.nodes()],
            wood_share: None,
            model_to_lattice: Mat4::IDENTITY,
        }
    }

    pub fn content_hash(&self) -> Hash64 {
        let mut h = xxhash_rust::xxh3::Xxh3::new();
        for v in self.dims.as_array() {
            h.update(&(v as u64).to_le_bytes());
        }
        h.update(bytemuck::cast_slice(&self.nu));
        if let Some(w) = &self.wood_share {
            h.update(b"wood");
            h.update(bytemuck::cast_slice(w));
        }
        h.update(bytemuck::cast_slice(&self.model_to_lattice.to_cols_array()));
        Hash64(h.digest())
    }
}

/// The solves a bake will run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    pub solutions: Vec<usize>,
    pub bands: usize,
    /// Each solution's flux vector is stored too (3 more fields per solution and band).
    pub moments: bool,
}

impl Plan {
    /// Stored fields: payload slots (file::slot_count) times solved bands.
    pub fn fields(&self) -> usize {
        file::slot_count(self.solutions.len(), self.moments) * self.bands
    }

    /// Bytes of the bake on a lattice of `nodes` (f32 fields): the one bake-size formula.
    pub fn bytes(&self, nodes: usize) -> usize {
        4 * self.fields() * nodes
    }

    /// The plan keeping only the base solutions in `keep` (a scene's reach,
    /// pipeline::reach), in the plan's order.
    pub fn only(mut self, keep: &[usize]) -> Plan {
        self.solutions.retain(|j| keep.contains(j));
        self
    }

    /// Its units, in payload order.
    pub fn units(&self) -> Vec<Unit> {
        self.solutions
            .iter()
            .flat_map(|&j| (0..self.bands).map(move |band| Unit { j, band }))
            .collect()
    }
}

pub fn plan(settings: &BakeSettings) -> Plan {
    let first = if settings.ambient { 0 } else { 1 };
    let bands = if settings.grey() {
        1
    } else {
        settings.bands.len()
    };
    Plan {
        solutions: (first..Q).collect(),
        bands,
        moments: settings.moments,
    }
}

/// A 64-bit content hash (xxh3), written as 16 hex digits in file names and headers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Hash64(pub u64);

/// The cache key of a bake.
pub type BakeKey = Hash64;

impl std::fmt::Display for Hash64 {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{:016x}", self.0)
    }
}

impl Serialize for Hash64 {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for Hash64 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        u64::from_str_radix(&s, 16)
            .map(Hash64)
            .map_err(|_| serde::de::Error::custom(format!("{s:?} is not a 64-bit hex hash")))
    }
}

/// The lighting model's version: bumped whenever the code changes what a bake holds for the
/// same input and settings (boundary values, stored quantity), so that cached bakes of the
/// old model are made again instead of used. 2: the ground in the lattice; 3: oblique steps
/// meet sqrt 2 as much matter (lattice/oblique.rs); 4: the ground emits what shading reads of
/// a Lambertian ground ([`GROUND_READ_GAIN`]); 5: the bottom layer holds what the ground
/// received (bake::ground).
pub const MODEL_VERSION: u32 = 5;

/// The lattice ground's emission over the ground's albedo (docs/lighting-model.md, "What
/// shading reads of the ground's light"). D3Q19's five upward directions all climb at 45
/// degrees or steeper, so an emission that conserves the ground's flux M carries a density of
/// only M, where shading reads 5/18 of a node's density on either side of a leaf: 5 M / 18. A
/// Lambertian ground of exitance M puts M / 2 on either side of a randomly oriented leaf above
/// it, so the lattice's ground emits 9/5 of its flux. The effective albedo is capped at 1,
/// so that no ground ever returns more than it receives (albedos above 5/9 read a little dark).
pub const GROUND_READ_GAIN: f64 = 9.0 / 5.0;

/// The albedo the lattice's ground emits with, for a ground of albedo `a`.
pub fn lattice_ground_albedo(a: f64) -> f64 {
    (a * GROUND_READ_GAIN).min(1.0)
}

/// The cache key: everything that determines a bake's contents.
pub fn key(input: &BakeInput, settings: &BakeSettings) -> BakeKey {
    #[derive(Serialize)]
    struct K<'a> {
        content: u64,
        settings: &'a BakeSettings,
        version: u32,
        model: u32,
    }
    let json = serde_json::to_vec(&K {
        content: input.content_hash().0,
        settings,
        version: file::FORMAT_VERSION,
        model: MODEL_VERSION,
    })
    .unwrap();
    Hash64(xxhash_rust::xxh3::xxh3_64(&json))
}

/// A baked model in memory.
pub struct Bake {
    pub header: BakeHeader,
    /// [solution][band][node].
    pub payload: Vec<f32>,
}

impl Bake {
    /// Field of base solution `j` in solved band `b`.
    pub fn field(&self, j: usize, b: usize) -> Option<&[f32]> {
        let s = self.header.solutions.iter().position(|&x| x == j)?;
        let n = self.header.nodes();
        let k = (s * self.header.solved_bands + b) * n;
        self.payload.get(k..k + n)
    }

    /// Axis `axis` of base solution `j`'s flux vector in solved band `b`, if the bake has
    /// moments (BakeHeader::slots).
    pub fn moment(&self, j: usize, b: usize, axis: usize) -> Option<&[f32]> {
        let h = &self.header;
        let s = h
            .solutions
            .iter()
            .position(|&x| x == j)
            .filter(|_| h.moments && axis < 3)?;
        let n = h.nodes();
        let k = (file::flux_slot(h.solutions.len(), s, axis) * h.solved_bands + b) * n;
        self.payload.get(k..k + n)
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        file::write(path, &self.header, &self.payload)
    }

    /// [`Bake::save`] staged into `out`, committed with the command's other files.
    pub fn stage(&self, out: &mut crate::io::atomic::Outputs, path: &Path) -> Result<()> {
        file::stage(out, path, &self.header, &self.payload)
    }

    pub fn load(path: &Path) -> Result<Self> {
        let (header, payload) = file::read(path)?;
        Ok(Bake { header, payload })
    }

    /// This bake and `more` (of the same model and settings, other base solutions) as one: the
    /// union of their solutions in index order, so the cache keeps what it had and grows by
    /// what a later render needed.
    pub fn merge(self, more: Bake) -> Result<Bake> {
        let (a, b) = (&self.header, &more.header);
        if a.key != b.key || a.quantity != b.quantity {
            return Err(Error::invalid(
                "bake merge",
                format!("keys {} and {}", a.key, b.key),
                "only parts of one bake (same model and settings) merge",
            ));
        }
        let mut solutions: Vec<usize> = a.solutions.iter().chain(&b.solutions).copied().collect();
        solutions.sort_unstable();
        solutions.dedup();
        let bands = a.solved_bands;
        let mut header = a.clone();
        header.solutions = solutions.clone();
        let mut payload = Vec::with_capacity(header.payload_floats());
        // Density slots in solution order, then (with moments) each solution's three axes.
        let from = |j: usize| {
            if a.solutions.contains(&j) {
                &self
            } else {
                &more
            }
        };
        for &j in &solutions {
            for band in 0..bands {
                payload.extend_from_slice(from(j).field(j, band).expect("listed solution"));
            }
        }
        if a.moments {
            for &j in &solutions {
                for axis in 0..3 {
                    for band in 0..bands {
                        payload.extend_from_slice(from(j).moment(j, band, axis).expect("moments"));
                    }
                }
            }
        }
        debug_assert_eq!(payload.len(), header.payload_floats());
        header.stats = a
            .stats
            .iter()
            .filter(|s| !b.solutions.contains(&s.solution))
            .chain(&b.stats)
            .cloned()
            .collect();
        header.stats.sort_by_key(|s| (s.solution, s.band));
        Ok(Bake { header, payload })
    }

    /// Loads a bake and refuses it unless it was made from this input with these settings.
    pub fn load_expecting(path: &Path, input: &BakeInput, settings: &BakeSettings) -> Result<Self> {
        let bake = Self::load(path)?;
        let want = key(input, settings);
        if bake.header.key != want {
            return Err(Error::bad_file(
                path,
                format!(
                    "bake does not match: made for {} (key {}), expected key {want} for {}: bake again",
                    bake.header.model, bake.header.key, input.model
                ),
            ));
        }
        Ok(bake)
    }
}

/// What a bake stores per base solution (written in the header as a sentence).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Quantity {
    /// B_0 whole, B_j minus the uncollided beam: what plant bakes store for shading.
    #[serde(rename = "scattered density: B_0 total, B_j minus the uncollided beam")]
    Scattered,
    /// The whole sampled density: what the coarse global grid stores (its ratios scale both
    /// the beam and the light scattered from it).
    #[serde(rename = "total density")]
    Total,
}

/// Runs every solve of the plan. `on_unit` is told after each (solution, band).
pub fn bake(
    input: &BakeInput,
    settings: &BakeSettings,
    solver: &mut dyn SteadySolver,
    on_unit: impl FnMut(&SolveStat),
) -> Result<Bake> {
    bake_quantity(input, settings, solver, Quantity::Scattered, on_unit)
}

/// One unit of a bake: base solution `j` in band `b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unit {
    pub j: usize,
    pub band: usize,
}

/// The units of a whole bake, in payload order.
pub fn units(settings: &BakeSettings) -> Vec<Unit> {
    plan(settings).units()
}

fn check_input(input: &BakeInput) -> Result<f64> {
    if input.nu.iter().any(|v| !(0.0..=1.0).contains(v)) {
        return Err(Error::invalid(
            "density nu",
            input.model.as_str(),
            "every node needs 0 <= nu <= 1",
        ));
    }
    Ok(input.nu.iter().fold(0.0f32, |m, &v| m.max(v)) as f64)
}

/// The lattice problem of one unit: its band's medium (and the bark where the input has
/// wood), its base solution's boundary, and the uncollided beams as the start state.
pub fn unit_problem(input: &BakeInput, settings: &BakeSettings, u: Unit) -> Result<Problem> {
    let nu_max = check_input(input)?.max(1e-6);
    let medium = settings.bands[u.band].medium()?;
    let omega = Omega::new(medium, settings.solver.transport, nu_max)?;
    let boundary = match settings.ground_of(u.band) {
        Some(a) => Boundary::base_over_ground(u.j, lattice_ground_albedo(a) as f32),
        None => Boundary::base(u.j),
    };
    let mut problem = Problem::from_beams(
        input.dims,
        input.nu.clone(),
        omega,
        boundary,
        medium.sigma_t(),
        (u.j > 0).then_some(u.j),
    )?;
    problem.moment = settings.moments;
    if let Some(share) = &input.wood_share {
        let bark = Omega::new(bark_medium(), settings.solver.transport, nu_max)?;
        problem = problem.with_mixture(share.clone(), bark)?;
    }
    Ok(problem)
}

/// Solves one unit: the stored field (its density, then with moments its flux vector
/// `[axis][node]`) and its statistics.
pub fn solve_unit(
    input: &BakeInput,
    settings: &BakeSettings,
    quantity: Quantity,
    u: Unit,
    solver: &mut dyn SteadySolver,
) -> Result<(Vec<f32>, SolveStat)> {
    let t = Instant::now();
    let problem = unit_problem(input, settings, u)?;
    let state = solver.solve(&problem, &settings.solver, None)?;
    Ok(finish_unit(
        input,
        quantity,
        u,
        &problem,
        state,
        t.elapsed().as_secs_f64(),
    ))
}

/// A unit's stored field and statistics from its problem's steady state.
pub(crate) fn finish_unit(
    input: &BakeInput,
    quantity: Quantity,
    u: Unit,
    problem: &Problem,
    mut state: SteadyState,
    seconds: f64,
) -> (Vec<f32>, SolveStat) {
    let (dims, n, j) = (input.dims, input.dims.nodes(), u.j);
    // The beam the solve started from: direction j's start field as the solver kept it (the
    // sweep marches it on the device), else as the host builds it.
    let beam = (j > 0 && quantity == Quantity::Scattered).then(|| match state.start.take() {
        Some(b) => b,
        None => problem.initial_direction(j),
    });
    // What the ground received, from the solved density before the beam is taken out of it.
    let ground = ground::received(problem, &state.density, beam.as_deref().map(|b| (j, b)));
    let mut field: Vec<f32> = match &beam {
        Some(b) => state
            .density
            .iter()
            .zip(b)
            .map(|(r, u)| (r - u).max(0.0))
            .collect(),
        None => state.density,
    };
    if let Some(mut m) = state.moment {
        // The beam's flux U_j c_j goes with its density.
        if let Some(b) = &beam {
            for (axis, &c) in C[j].iter().enumerate().filter(|(_, &c)| c != 0) {
                let out = &mut m[axis * n..(axis + 1) * n];
                out.iter_mut().zip(b).for_each(|(o, u)| *o -= c as f32 * u);
            }
        }
        field.extend_from_slice(&m);
    }
    if let Some(g) = ground {
        // The bottom layer lies below the floor: it holds what the ground received
        // (bake::ground), and the flux vector's copies the first layer's.
        let plane = dims.nx * dims.ny;
        let mut fields = field.chunks_exact_mut(n);
        if let Some(f) = fields.next() {
            f[..plane].copy_from_slice(&g);
        }
        for f in fields {
            f.copy_within(plane..2 * plane, 0);
        }
    }
    let stat = SolveStat {
        solution: j,
        band: u.band,
        steps: state.steps,
        residual: state.residual,
        converged: state.converged,
        seconds,
    };
    (field, stat)
}

/// The bake of base solutions `solutions` from their units' results, in [`Plan::units`] order
/// (from one rank or many).
pub fn assemble(
    input: &BakeInput,
    settings: &BakeSettings,
    quantity: Quantity,
    solutions: &[usize],
    results: Vec<(Vec<f32>, SolveStat)>,
) -> Result<Bake> {
    let plan = plan(settings).only(solutions);
    let n = input.dims.nodes();
    let (nsol, bands) = (plan.solutions.len(), plan.bands);
    // A unit's fields: its density, then with moments its flux vector's three axes.
    let expect = file::slot_count(1, plan.moments) * n;
    if results.len() != nsol * bands || results.iter().any(|r| r.0.len() != expect) {
        return Err(Error::invalid(
            "bake units",
            results.len(),
            "do not cover the plan",
        ));
    }
    // Unit u = (solution slot s, band b): its density into slot s, its flux axes into their
    // slots (file::flux_slot).
    let mut payload = vec![0.0f32; plan.fields() * n];
    let mut stats = Vec::new();
    for (u, (f, st)) in results.into_iter().enumerate() {
        let (slot, band) = (u / bands, u % bands);
        for (part, field) in f.chunks_exact(n).enumerate() {
            let target = match part {
                0 => slot,
                k => file::flux_slot(nsol, slot, k - 1),
            };
            let at = (target * bands + band) * n;
            payload[at..at + n].copy_from_slice(field);
        }
        stats.push(st);
    }
    let header = BakeHeader {
        model: input.model.clone(),
        content_hash: input.content_hash(),
        key: key(input, settings),
        dims: input.dims.as_array(),
        model_to_lattice: input.model_to_lattice.to_cols_array(),
        solver: settings.solver.clone(),
        bands: settings.bands.clone(),
        ground: settings.ground_albedo.clone(),
        moments: plan.moments,
        solved_bands: plan.bands,
        solutions: plan.solutions,
        quantity,
        stats,
    };
    if payload.len() != header.payload_floats() {
        return Err(Error::invalid(
            "bake units",
            payload.len(),
            "do not cover the plan",
        ));
    }
    Ok(Bake { header, payload })
}

/// [`bake`], storing `quantity`.
pub fn bake_quantity(
    input: &BakeInput,
    settings: &BakeSettings,
    solver: &mut dyn SteadySolver,
    quantity: Quantity,
    mut on_unit: impl FnMut(&SolveStat),
) -> Result<Bake> {
    settings.validate()?;
    check_input(input)?;
    let mut results = Vec::new();
    for u in units(settings) {
        let r = solve_unit(input, settings, quantity, u, solver)?;
        on_unit(&r.1);
        results.push(r);
    }
    assemble(
        input,
        settings,
        quantity,
        &plan(settings).solutions,
        results,
    )
}
