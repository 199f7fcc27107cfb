//! What a bake computes and how its steady states are found: `[bake]` and `[bake.solver]`.

use serde::{Deserialize, Serialize};

use super::band::Band;
use crate::error::{Error, Result};
use crate::lattice::grid::Dims;
use crate::lattice::omega::Transport;

/// How a steady state is found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Stop when the sampled field (where fragments sample it) changes by less than this,
    /// relative to its maximum, per step (averaged over a check interval). Default 3e-4,
    /// chosen from `forestcl eval`'s Pareto front: against the reference path tracer it gave
    /// the same image errors as 3e-5 (to three decimals, on the catalpa at lattice 64 and 128
    /// and on the default scene) in 65-75 % of the bake time (docs/accuracy.md).
    pub tolerance: f64,
    /// Step cap; 0 means 8 x the longest lattice edge (the paper needed about 2 x). Reaching
    /// the cap is reported as not converged.
    pub max_steps: usize,
    /// Steps between residual checks (each check reads the field back). Default 8.
    pub check_every: usize,
    /// `absorbing` (default: a true sink, as leaves need) or `seed` (literal to the paper).
    pub transport: Transport,
    /// How the steady state is found: `time-stepping` (eq. 2 stepped until it stops changing)
    /// or `sweep` (transport sweeps with the scattering source lagged, solve/sweep).
    pub method: Method,
    /// Sweep only: stop when the estimated error of the sampled field (max norm, from the
    /// last passes' changes as a geometric tail), relative to the light scattered (what a bake
    /// stores beside the exact beams), falls below this. Default 1e-3: on the catalpa's bake
    /// every unit then lies within 1e-3 of the fixed point (benches/bake.rs, docs/solver.md).
    pub sweep_tolerance: f64,
    /// Sweep only: pass cap; 0 means 8 x the longest lattice edge. Reaching it is reported
    /// as not converged.
    pub max_passes: usize,
}

/// How a steady state is found (`[bake.solver] method`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Step eq. (2) in time until the sampled field stops changing.
    TimeStepping,
    /// Source iteration: sweep each direction upwind with the scattering source lagged.
    Sweep,
}

impl Method {
    /// The name as configuration and reports spell it.
    pub fn name(self) -> &'static str {
        match self {
            Method::TimeStepping => "time-stepping",
            Method::Sweep => "sweep",
        }
    }

    /// What a solve counts (`SteadyState::steps`): time steps or sweep passes.
    pub fn unit(self) -> &'static str {
        match self {
            Method::TimeStepping => "steps",
            Method::Sweep => "passes",
        }
    }
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            tolerance: 3e-4,
            max_steps: 0,
            check_every: 8,
            transport: Transport::Absorbing,
            method: Method::Sweep,
            sweep_tolerance: 1e-3,
            max_passes: 0,
        }
    }
}

impl SolverSettings {
    pub fn step_cap(&self, dims: Dims) -> usize {
        if self.max_steps > 0 {
            self.max_steps
        } else {
            8 * dims.nx.max(dims.ny).max(dims.nz)
        }
    }

    /// Device bytes one solve on `dims` needs with this method.
    pub fn device_bytes(&self, dims: Dims) -> usize {
        match self.method {
            Method::TimeStepping => dims.solve_bytes(),
            Method::Sweep => dims.sweep_bytes(),
        }
    }

    /// Pass cap of a sweep solve.
    pub fn pass_cap(&self, dims: Dims) -> usize {
        if self.max_passes > 0 {
            self.max_passes
        } else {
            8 * dims.nx.max(dims.ny).max(dims.nz)
        }
    }

    pub fn validate(&self) -> Result<()> {
        for (key, v) in [
            ("bake.solver.tolerance", self.tolerance),
            ("bake.solver.sweep_tolerance", self.sweep_tolerance),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::invalid(key, v, "must be a positive number"));
            }
        }
        Ok(())
    }
}

/// What a bake computes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BakeSettings {
    /// Lattice nodes on the model's longest edge (the paper: 128).
    pub size: usize,
    /// Bake the ambient (sky) solution B_0. Off, it is left out and scenes cannot use
    /// ambient light ([lighting] ambient = 0). The shading scale lives in [lighting], so
    /// changing it never invalidates a bake.
    pub ambient: bool,
    /// Leaf optics per band; default: PROSPECT-D blue, green, red (scene::optics). Bands with
    /// equal optics are grey: one solve serves them all.
    pub bands: Vec<Band>,
    pub solver: SolverSettings,
    /// Bake the scene's ground (`[ground]`, when enabled) into every model's lattice as a
    /// diffusely reflecting floor at z = 0 of the model: the base solutions then hold the light
    /// the ground sends up, and B_0 sees sky only from above (docs/lighting-model.md). Default
    /// true; false bakes plants floating in open sky (the paper's model).
    pub ground: bool,
    /// Store each solution's flux vector `J = sum_i f_i c_i` beside its density (4 x the
    /// bake's size), so that shading lights each side of a leaf by what reaches that side
    /// instead of treating the field as isotropic (docs/lighting-model.md). Default false:
    /// measured against the reference it changed the errors by less than 0.02 at 4 x the
    /// memory (docs/accuracy.md).
    pub moments: bool,
    /// The ground's albedo per band, set from the scene's `[ground]` when `ground` is on (not a
    /// key of `[bake]`); None: no ground in the lattice.
    #[serde(skip_deserializing, skip_serializing_if = "Option::is_none")]
    pub ground_albedo: Option<Vec<f64>>,
}

impl Default for BakeSettings {
    fn default() -> Self {
        BakeSettings {
            size: 128,
            ambient: true,
            bands: super::band::default_bands(),
            solver: SolverSettings::default(),
            ground: true,
            moments: false,
            ground_albedo: None,
        }
    }
}

impl BakeSettings {
    /// True if one solve serves every band: equal leaf optics and, with a ground, equal albedo.
    pub fn grey(&self) -> bool {
        let ground = self.ground_albedo.as_ref();
        super::band::is_grey(&self.bands)
            && ground.is_none_or(|a| a.windows(2).all(|w| w[0] == w[1]))
    }

    /// The ground under band `band`'s solves, if the lattice has one.
    pub fn ground_of(&self, band: usize) -> Option<f64> {
        self.ground_albedo.as_ref().map(|a| a[band])
    }

    /// What `forestcl bake` asks for: the `[bake]` table of `config` (defaults without one)
    /// with the lattice size overridden by `size`, checked.
    pub fn requested(config: Option<&std::path::Path>, size: Option<usize>) -> Result<Self> {
        let mut s = match config {
            Some(p) => super::Config::load(p)?.bake,
            None => BakeSettings::default(),
        };
        if let Some(n) = size {
            s.size = n;
        }
        s.validate()?;
        Ok(s)
    }

    pub fn validate(&self) -> Result<()> {
        Dims::cube(self.size)?;
        if self.bands.is_empty() {
            return Err(Error::invalid("bands", "[]", "need at least one band"));
        }
        for b in &self.bands {
            b.medium()?;
        }
        if let Some(a) = &self.ground_albedo {
            if a.len() != self.bands.len() || a.iter().any(|v| !(0.0..=1.0).contains(v)) {
                return Err(Error::invalid(
                    "ground albedo",
                    format!("{a:?}"),
                    "needs one value in [0, 1] per band",
                ));
            }
        }
        self.solver.validate()
    }
}
