//! Stiff and extreme cases, and what forestcl does with each: finite and converged (or stopped
//! at its step cap, said so), or refused with its message. `cargo bench --bench stability`
//! writes the table for docs/accuracy.md; the test suite runs the small cases.

use std::sync::Arc;

use std::fmt::Write;

use crate::cl::Runtime;
use crate::config::SolverSettings;
use crate::error::Result;
use crate::lattice::d3q19::Q;
use crate::lattice::grid::{Boundary, Dims};
use crate::lattice::omega::{Medium, Omega, Transport};
use crate::solve::steady::{Backend, SteadySolver};
use crate::solve::Problem;
use crate::solve::TimeStepping;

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

pub fn run_case(rt: &Arc<Runtime>, c: &Case) -> Outcome {
    match solve(rt, c) {
        Ok(o) => o,
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

fn solve(rt: &Arc<Runtime>, c: &Case) -> Result<Outcome> {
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
    let st = TimeStepping::new(Backend::OpenCl(rt.clone())).solve(&problem, &settings, None)?;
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
            c.what.replace('|', "\\|"),
            c.transport,
            c.edge,
            c.base
        );
    }
    s
}

/// Scene-level cases, rendered (16 x 12, the `small` preset at lattice 12): the sun at the
/// zenith, on the horizon and below it, and empty or degenerate models. Model files are
/// written into `dir`. Returns (case, outcome) lines.
pub fn scene_cases(rt: &Arc<Runtime>, dir: &std::path::Path) -> Vec<(String, String)> {
    use crate::render::job::{prepare, tiles, FrameSpec};
    let tree = "[bake]\nsize = 12\n[[model]]\nname = \"t\"\npreset = \"small\"\n[[instance]]\nmodel = \"t\"\n\
        [camera]\nposition = [0.0, -5.0, 1.2]\nlook_at = [0.0, 0.0, 1.0]\n";
    let objs = [
        ("no faces", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
        (
            "only zero-area triangles",
            "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
        ),
        ("a single triangle", "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n"),
    ];
    let mut scenes: Vec<(String, String, f64)> = [90.0, 0.0, -5.0]
        .iter()
        .map(|&el| (format!("sun elevation {el} degrees"), tree.to_string(), el))
        .collect();
    for (what, obj) in objs {
        let name = what.replace(' ', "_");
        let path = dir.join(format!("{name}.obj"));
        if let Err(e) = std::fs::write(&path, obj) {
            scenes.push((
                what.into(),
                format!("could not write {}: {e}", path.display()),
                0.0,
            ));
            continue;
        }
        let text = format!(
            "[bake]\nsize = 12\n[[model]]\nname = \"m\"\nobj = \"{name}.obj\"\nup = \"z\"\n[[instance]]\nmodel = \"m\"\n\
             [camera]\nposition = [0.3, -4.0, 0.3]\nlook_at = [0.3, 0.0, 0.3]\n"
        );
        scenes.push((format!("model with {what}"), text, 40.0));
    }
    scenes
        .into_iter()
        .map(|(what, text, el)| {
            let outcome = (|| -> Result<String> {
                let config = crate::config::Config::parse(&text, &dir.join("case.toml"))?;
                let scene = crate::scene::Scene::from_config(config, "case", dir)?;
                let mut p = prepare(rt, scene, &dir.join("cache"), |_, _, _| {})?;
                let f = FrameSpec {
                    width: 16,
                    height: 12,
                    spp: 1,
                    seed: 1,
                    sun_azimuth: 30.0,
                    sun_elevation: el,
                };
                let img = p.render(&f, &tiles(16, 12, 16), |_| {})?.0;
                let bad = img
                    .data
                    .iter()
                    .filter(|v| !v.is_finite() && **v != f32::INFINITY)
                    .count();
                let hit = img
                    .data
                    .chunks(crate::render::layout::SHADE_CHANNELS)
                    .filter(|p| p[crate::render::layout::CH_ALPHA] > 0.0)
                    .count();
                Ok(if bad == 0 {
                    format!("finite: {hit} of 192 pixels hit a surface")
                } else {
                    format!("**broken**: {bad} values not finite")
                })
            })()
            .unwrap_or_else(|e| format!("refused: {e}"));
            (what, outcome)
        })
        .collect()
}
