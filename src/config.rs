//! Typed configuration with documented defaults, in one place. Every struct rejects unknown
//! keys, so a typo in a file is an error naming the file, line and column.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::lattice::grid::Dims;
use crate::lattice::omega::Transport;
use crate::scene::optics::Band;

/// How a steady state is found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Stop when the sampled field (where fragments sample it) changes by less than this,
    /// relative to its maximum, per step (averaged over a check interval). Default 3e-5: on the
    /// built-in crown at 128^3 it left an error of about 1e-4 of the field's maximum against a
    /// run 1000 x tighter (docs/solver.md).
    pub tolerance: f64,
    /// Step cap; 0 means 8 x the longest lattice edge (the paper needed about 2 x). Reaching
    /// the cap is reported as not converged.
    pub max_steps: usize,
    /// Steps between residual checks (each check reads the field back). Default 8.
    pub check_every: usize,
    /// `absorbing` (default: a true sink, as leaves need) or `seed` (literal to the paper).
    pub transport: Transport,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            tolerance: 3e-5,
            max_steps: 0,
            check_every: 8,
            transport: Transport::Absorbing,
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

    pub fn validate(&self) -> Result<()> {
        if !(self.tolerance > 0.0 && self.tolerance.is_finite()) {
            return Err(Error::invalid(
                "solver.tolerance",
                self.tolerance,
                "must be a positive number",
            ));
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
    /// Scale of the ambient (sky) term in shading; 0 leaves the ambient solve B_0 out.
    pub ambient_scale: f64,
    /// Leaf optics per band; default: PROSPECT-D blue, green, red (scene::optics). Bands with
    /// equal optics are grey: one solve serves them all.
    pub bands: Vec<Band>,
    pub solver: SolverSettings,
}

impl Default for BakeSettings {
    fn default() -> Self {
        BakeSettings {
            size: 128,
            ambient_scale: 1.0,
            bands: crate::scene::optics::default_bands(),
            solver: SolverSettings::default(),
        }
    }
}

impl BakeSettings {
    pub fn validate(&self) -> Result<()> {
        Dims::cube(self.size)?;
        if !(self.ambient_scale >= 0.0 && self.ambient_scale.is_finite()) {
            return Err(Error::invalid(
                "ambient_scale",
                self.ambient_scale,
                "must be >= 0",
            ));
        }
        if self.bands.is_empty() {
            return Err(Error::invalid("bands", "[]", "need at least one band"));
        }
        for b in &self.bands {
            b.medium()?;
        }
        self.solver.validate()
    }
}

/// A configuration file: `[bake]` and `[bake.solver]` tables, every key optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub bake: BakeSettings,
}

impl Config {
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let cfg: Config = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| line_col(text, s.start))
                .map(|(l, c)| format!("line {l}, column {c}: "));
            Error::Config {
                path: path.into(),
                detail: format!("{}{}", at.unwrap_or_default(), e.message()),
            }
        })?;
        cfg.bake.validate().map_err(|e| Error::Config {
            path: path.into(),
            detail: e.to_string(),
        })?;
        Ok(cfg)
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map(|p| p + 1).unwrap_or(0) + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_keys_are_errors_with_line_and_column() {
        let e = Config::parse(
            "[bake]\nsize = 32\nsolver = { tolerence = 1e-4 }\n",
            Path::new("x.toml"),
        )
        .unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("x.toml") && m.contains("line 3") && m.contains("tolerence"),
            "{m}"
        );
    }

    #[test]
    fn defaults_round_trip_and_validate() {
        let c = Config::default();
        let text = toml::to_string(&c).unwrap();
        assert_eq!(Config::parse(&text, Path::new("d.toml")).unwrap(), c);
        assert!(Config::parse("[bake]\nsize = 2\n", Path::new("s.toml")).is_err());
    }
}
