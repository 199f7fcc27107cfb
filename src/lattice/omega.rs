//! The collision (scattering) matrix Omega of eqs. (3)-(5), with the lattice Henyey-Greenstein
//! phase function of eq. (8) normalised per column as eq. (7) intends.
//!
//! Built in f64 on the host; the kernels receive it as f32. Column `j` is the incoming
//! direction, row `i` the outgoing one: `f_i += nu * sum_j Omega_ij f_j`.

use super::d3q19::{cosine, OPP, Q, W};
use crate::error::{Error, Result};

/// How the rest direction `f_0` treats absorbed photons.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Transport {
    /// Literal to the paper: `Omega_i0 = w_i`, so what `f_0` absorbed is re-emitted
    /// isotropically at the next step. Conserves photons even with `sigma_a > 0` (docs/lighting-model.md, defect 1).
    Seed,
    /// A true sink: `Omega_i0 = 0`; `f_0` only records what was absorbed in the last step, and
    /// moving photons decay by `(1 - nu sigma_a)` per step. Leaves absorb 70-95 % of light.
    Absorbing,
}

impl std::str::FromStr for Transport {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "seed" => Ok(Transport::Seed),
            "absorbing" => Ok(Transport::Absorbing),
            _ => Err(Error::invalid(
                "transport",
                s,
                "expected `seed` or `absorbing`",
            )),
        }
    }
}

/// Optical parameters of one material at one wavelength, in lattice units.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Medium {
    /// Scattering coefficient, in [0, 1].
    pub sigma_s: f64,
    /// Absorption coefficient, in [0, 1].
    pub sigma_a: f64,
    /// Henyey-Greenstein asymmetry, in [-1, 1].
    pub g: f64,
}

impl Medium {
    pub fn new(sigma_s: f64, sigma_a: f64, g: f64) -> Result<Self> {
        let m = Medium {
            sigma_s,
            sigma_a,
            g,
        };
        m.validate()?;
        Ok(m)
    }

    pub fn sigma_t(&self) -> f64 {
        self.sigma_s + self.sigma_a
    }

    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("sigma_s", self.sigma_s), ("sigma_a", self.sigma_a)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::invalid(name, v, "must lie in [0, 1]"));
            }
        }
        if !(-1.0..=1.0).contains(&self.g) {
            return Err(Error::invalid("g", self.g, "must lie in [-1, 1]"));
        }
        Ok(())
    }
}

/// The normalised lattice phase function `pn_ij` (i, j = 1..18), index 0 unused.
///
/// `p_ij = (1 - g^2) / (1 - 2 g n_i.n_j + g^2)^(3/2)` (eq. 8), and
/// `pn_ij = p_ij / D_j` with `D_j = sum_k w_k p_kj` so that `sum_i w_i pn_ij = 1` (eq. 7).
/// The factor `1 - g^2` cancels in the ratio, and each column is scaled by its smallest
/// denominator, so nothing overflows as `|g| -> 1`; `g = +-1` is taken as its limit
/// (all scattering into the incoming direction, or its opposite).
pub fn phase_matrix(g: f64) -> [[f64; Q]; Q] {
    let mut pn = [[0.0; Q]; Q];
    for j in 1..Q {
        if g.abs() >= 1.0 {
            let i = if g > 0.0 { j } else { OPP[j] };
            pn[i][j] = 1.0 / W[i];
            continue;
        }
        // d_ij = 1 - 2 g cos + g^2 = (1 - g)^2 + 2 g (1 - cos): exact near g -> 1.
        let d = |i: usize| {
            let c = cosine(i, j);
            if g >= 0.0 {
                (1.0 - g) * (1.0 - g) + 2.0 * g * (1.0 - c)
            } else {
                (1.0 + g) * (1.0 + g) - 2.0 * g * (1.0 + c)
            }
        };
        let dmin = (1..Q).map(d).fold(f64::INFINITY, f64::min);
        let mut col = [0.0; Q];
        let mut norm = 0.0;
        for i in 1..Q {
            col[i] = (dmin / d(i)).powf(1.5);
            norm += W[i] * col[i];
        }
        for i in 1..Q {
            pn[i][j] = col[i] / norm;
        }
    }
    pn
}

/// Omega for one medium and transport variant, in f64.
#[derive(Clone, Debug, PartialEq)]
pub struct Omega {
    pub m: [[f64; Q]; Q],
    pub medium: Medium,
    pub transport: Transport,
}

impl Omega {
    /// Builds Omega (eqs. 3-5) and checks that the explicit update keeps positivity for every
    /// density up to `nu_max`.
    pub fn new(medium: Medium, transport: Transport, nu_max: f64) -> Result<Self> {
        medium.validate()?;
        let pn = phase_matrix(medium.g);
        let mut m = [[0.0; Q]; Q];
        m[0][0] = -1.0;
        for j in 1..Q {
            m[0][j] = medium.sigma_a;
        }
        for i in 1..Q {
            if transport == Transport::Seed {
                m[i][0] = W[i];
            }
            for j in 1..Q {
                m[i][j] = medium.sigma_s * W[i] * pn[i][j];
            }
            m[i][i] -= medium.sigma_t();
        }
        let omega = Omega {
            m,
            medium,
            transport,
        };
        omega.check_positivity(nu_max)?;
        Ok(omega)
    }

    /// `I + nu Omega` has no negative entry iff `nu (sigma_t - sigma_s w_i pn_ii) <= 1` for all i
    /// (docs/lighting-model.md, defect 2); off-diagonal entries are never negative.
    pub fn check_positivity(&self, nu_max: f64) -> Result<()> {
        // Edge steps meet more matter than axial ones (lattice/oblique.rs).
        let nu_edge = super::oblique::edge_density(nu_max as f32) as f64;
        for i in 0..Q {
            let nu = if i == 0 || super::d3q19::is_axial(i) {
                nu_max
            } else {
                nu_edge.max(nu_max)
            };
            let loss = -nu * self.m[i][i];
            if loss > 1.0 + 1e-12 {
                let Medium {
                    sigma_s,
                    sigma_a,
                    g,
                } = self.medium;
                return Err(Error::Unstable {
                    detail: format!(
                        "nu * (sigma_t - sigma_s w_{i} pn_{i}{i}) = {loss:.6} exceeds the limit 1 \
                         (nu = {nu}, sigma_s = {sigma_s}, sigma_a = {sigma_a}, g = {g}); \
                         the explicit update would create negative photon densities: \
                         keep sigma_s + sigma_a <= 1"
                    ),
                });
            }
        }
        Ok(())
    }

    /// Row-major f32 copy for the kernels.
    pub fn to_f32(&self) -> [f32; Q * Q] {
        let mut out = [0.0f32; Q * Q];
        for i in 0..Q {
            for j in 0..Q {
                out[i * Q + j] = self.m[i][j] as f32;
            }
        }
        out
    }

    /// Mean cosine of the discrete phase function for incoming direction `j`.
    pub fn mean_cosine(&self, j: usize) -> f64 {
        let pn = phase_matrix(self.medium.g);
        (1..Q).map(|i| W[i] * pn[i][j] * cosine(i, j)).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn omega(s: f64, a: f64, g: f64, t: Transport) -> Omega {
        Omega::new(Medium::new(s, a, g).unwrap(), t, 1.0).unwrap()
    }

    #[test]
    fn seed_columns_sum_to_zero() {
        for g in [-1.0, -0.999, -0.5, 0.0, 0.3, 0.999, 1.0] {
            let o = omega(0.6, 0.3, g, Transport::Seed);
            for j in 0..Q {
                let s: f64 = (0..Q).map(|i| o.m[i][j]).sum();
                assert!(s.abs() < 1e-14, "g={g} column {j} sums to {s}");
            }
        }
    }

    #[test]
    fn absorbing_moving_columns_lose_sigma_a() {
        let o = omega(0.6, 0.3, 0.4, Transport::Absorbing);
        for j in 1..Q {
            let s: f64 = (1..Q).map(|i| o.m[i][j]).sum();
            assert!((s + 0.3).abs() < 1e-14);
        }
    }

    #[test]
    fn phase_is_finite_normalised_and_tends_to_its_limit() {
        for g in [-1.0, -0.999_999, -0.999, 0.0, 0.5, 0.999, 0.999_999, 1.0] {
            let pn = phase_matrix(g);
            for j in 1..Q {
                let s: f64 = (1..Q).map(|i| W[i] * pn[i][j]).sum();
                assert!((s - 1.0).abs() < 1e-13, "g={g} j={j}: {s}");
                assert!((1..Q).all(|i| pn[i][j].is_finite() && pn[i][j] >= 0.0));
            }
        }
        let (near, lim) = (phase_matrix(1.0 - 1e-9), phase_matrix(1.0));
        for j in 1..Q {
            for i in 1..Q {
                assert!((near[i][j] - lim[i][j]).abs() < 1e-6 * lim[j][j]);
            }
        }
    }

    #[test]
    fn discrete_mean_cosine_matches_the_documented_values() {
        // Notes: g = 0.5 gives 0.585 (axial) / 0.500 (edge); g = 0.8: 0.959 / 0.917.
        for (g, ax, ed) in [
            (0.3, 0.321, 0.296),
            (0.5, 0.585, 0.500),
            (0.8, 0.959, 0.917),
        ] {
            let o = omega(1.0, 0.0, g, Transport::Seed);
            assert!(
                (o.mean_cosine(1) - ax).abs() < 1e-3,
                "{g}: {}",
                o.mean_cosine(1)
            );
            assert!(
                (o.mean_cosine(7) - ed).abs() < 1e-3,
                "{g}: {}",
                o.mean_cosine(7)
            );
        }
    }

    #[test]
    fn positivity_limit_is_enforced() {
        // sigma_s = 1.2 is out of range; sigma_s = sigma_a = 1 violates the limit.
        assert!(Medium::new(1.2, 0.3, 0.0).is_err());
        let e = Omega::new(Medium::new(1.0, 1.0, 0.0).unwrap(), Transport::Seed, 1.0);
        let msg = e.unwrap_err().to_string();
        assert!(msg.contains("exceeds the limit 1"), "{msg}");
        // The same medium is fine at low density; edge steps meet more of it than axial ones
        // (1 - 0.55^sqrt 2 = 0.57 at nu = 0.45), and they decide.
        assert!(Omega::new(Medium::new(1.0, 1.0, 0.0).unwrap(), Transport::Seed, 0.3).is_ok());
        assert!(Omega::new(Medium::new(1.0, 1.0, 0.0).unwrap(), Transport::Seed, 0.45).is_err());
    }
}
