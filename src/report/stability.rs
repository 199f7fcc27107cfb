//! Stiff and extreme cases, and what forestcl does with each: finite and converged (or stopped
//! at its step cap, said so), or refused with its message. `cargo bench --bench stability`
//! writes the table for docs/accuracy.md; the test suite runs the small cases.

use std::fmt::Write;

use crate::config::SolverSettings;
use crate::error::Result;
use crate::lattice::d3q19::Q;
use crate::lattice::grid::{Boundary, Dims};
use crate::lattice::omega::{Medium, Omega, Transport};
use crate::solve::steady::{Backend, SteadySolver, TimeStepping};
use crate::solve::Problem;

/// A lattice case: a uniform medium of density `nu` on an `edge`^3 lattice, lit by base
/// solution `base` (0: sky all round, 6: a beam straight down).
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    pub what: String,
    pub edge: usize,
    pub sigma_s: f64,
    pub sigma_a: f64,
    pub g: f64,
    pub nu: f64,
    pub transport: Transport,
    pub base: usize,
    /// Step cap (0: the solver's default, 8 x the edge).
    pub max_steps: usize,
}

fn case(what: &str, s: f64, a: f64, g: f64, nu: f64) -> Case {
    Case {
        what: what.into(),
        edge: 16,
        sigma_s: s,
        sigma_a: a,
        g,
        nu,
        transport: Transport::Absorbing,
        base: 6,
        max_steps: 0,
    }
}

/// The cases, lattices up to `max_edge` nodes on a side.
pub fn cases(max_edge: usize) -> Vec<Case> {
    let mut v = vec![
        case("vacuum medium (sigma_s = sigma_a = 0)", 0.0, 0.0, 0.0, 1.0),
        case(
            "pure scatterer (sigma_s = 1, sigma_a = 0)",
            1.0,
            0.0,
            0.0,
            1.0,
        ),
        case(
            "pure absorber (sigma_s = 0, sigma_a = 1)",
            0.0,
            1.0,
            0.0,
            1.0,
        ),
        case(
            "sigma_t at the positivity limit (0.999 + 0.001)",
            0.999,
            0.001,
            0.0,
            1.0,
        ),
        case("sigma_t past it (1.2 + 0.3)", 1.2, 0.3, 0.0, 1.0),
        case("negative sigma_s", -0.1, 0.5, 0.0, 1.0),
        case("g = -1 (all back-scattered)", 0.3, 0.7, -1.0, 1.0),
        case("g = -0.999", 0.3, 0.7, -0.999, 1.0),
        case("g = 0.999", 0.3, 0.7, 0.999, 1.0),
        case("g = +1 (all forward)", 0.3, 0.7, 1.0, 1.0),
        case("|g| > 1", 0.3, 0.7, 1.5, 1.0),
        case("nu = 1, leaf optics", 0.3, 0.7, 0.1, 1.0),
        case("nu -> 1 (0.999999)", 0.3, 0.7, 0.1, 0.999_999),
        case("empty lattice (nu = 0)", 0.3, 0.7, 0.1, 0.0),
        case("nu > 1", 0.3, 0.7, 0.1, 1.5),
    ];
    let seed = |c: Case| Case {
        what: format!("{}, seed transport", c.what),
        transport: Transport::Seed,
        ..c
    };
    v.push(seed(case("pure scatterer", 1.0, 0.0, 0.0, 1.0)));
    v.push(seed(case("leaf optics", 0.3, 0.7, 0.1, 1.0)));
    v.push(Case {
        what: "ambient B_0, dense leaf optics".into(),
        base: 0,
        ..case("", 0.3, 0.7, 0.1, 1.0)
    });
    for edge in [2, 3, 4, 8, 64, 128, 256, 512, 2048] {
        if edge > max_edge && edge <= 1024 {
            continue;
        }
        let big = (256..=1024).contains(&edge);
        v.push(Case {
            what: if big {
                format!("{edge}^3 lattice, first 16 steps only (memory and finiteness)")
            } else {
                format!("{edge}^3 lattice")
            },
            edge,
            max_steps: if big { 16 } else { 0 },
            ..case("", 0.3, 0.7, 0.1, 0.4)
        });
    }
    v
}

/// What happened to a case.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Finite and non-negative everywhere; converged or stopped at the cap.
    Finite {
        converged: bool,
        steps: usize,
        residual: f64,
        max_density: f64,
    },
    /// Refused before solving, with the message a user sees.
    Refused(String),
    /// A NaN, Inf or negative density: a bug.
    Broken(String),
}

pub fn run_case(c: &Case) -> Outcome {
    match solve(c) {
        Ok(o) => o,
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

fn solve(c: &Case) -> Result<Outcome> {
    let d = Dims::cube(c.edge)?;
    if !(0.0..=1.0).contains(&c.nu) {
        return Err(crate::error::Error::invalid(
            "density nu",
            c.nu,
            "every node needs 0 <= nu <= 1",
        ));
    }
    let medium = Medium::new(c.sigma_s, c.sigma_a, c.g)?;
    let omega = Omega::new(medium, c.transport, c.nu)?;
    let nu = vec![c.nu as f32; d.nodes()];
    let problem = Problem::new(
        d,
        nu,
        omega,
        Boundary::base(c.base),
        vec![0.0; Q * d.nodes()],
    );
    let settings = SolverSettings {
        transport: c.transport,
        max_steps: c.max_steps,
        ..SolverSettings::default()
    };
    let st = TimeStepping::new(Backend::OpenCl).solve(&problem, &settings, None)?;
    let bad = st
        .density
        .iter()
        .filter(|v| !(v.is_finite() && **v >= 0.0))
        .count();
    if bad > 0 || !st.residual.is_finite() {
        return Ok(Outcome::Broken(format!(
            "{bad} nodes not finite or negative, residual {}",
            st.residual
        )));
    }
    Ok(Outcome::Finite {
        converged: st.converged,
        steps: st.steps,
        residual: st.residual,
        max_density: st.density.iter().fold(0.0f32, |m, v| m.max(*v)) as f64,
    })
}

/// The Markdown table of `rows`.
pub fn table(rows: &[(Case, Outcome)]) -> String {
    let mut s = String::from("| case | transport | lattice | outcome |\n|---|---|---|---|\n");
    for (c, o) in rows {
        let out = match o {
            Outcome::Finite {
                converged,
                steps,
                residual,
                max_density,
            } => format!(
                "finite, {} after {steps} steps (residual {residual:.1e}, largest density {max_density:.3})",
                if *converged { "converged" } else { "stopped at the step cap" }
            ),
            Outcome::Refused(m) => format!("refused: {}", m.replace('|', "/")),
            Outcome::Broken(m) => format!("**broken**: {m}"),
        };
        let _ = writeln!(
            s,
            "| {} | {:?} | {}^3, B_{} | {out} |",
            c.what, c.transport, c.edge, c.base
        );
    }
    s
}
