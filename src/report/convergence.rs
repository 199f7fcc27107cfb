//! Error against run time for the solver: a tightly converged run is the reference, then a
//! fresh run records per step its residual, its error against the reference and the time
//! spent stepping. Written as CSV with an SVG plot beside it.

use std::fmt::Write;
use std::path::Path;

use crate::config::SolverSettings;
use crate::error::Result;
use crate::io::atomic::write_atomic;
use crate::io::svg::{log_plot, Series};
use crate::solve::problem::Problem;
use crate::solve::steady::{new_stepper, run_to_steady, Backend, SteadyState, TraceRow};

/// The reference run's settings: 1000 x tighter tolerance, 4 x the step cap.
pub fn reference_settings(s: &SolverSettings, problem: &Problem) -> SolverSettings {
    SolverSettings {
        tolerance: (s.tolerance * 1e-3).max(1e-10),
        max_steps: 4 * s.step_cap(problem.dims),
        sweep_tolerance: (s.sweep_tolerance * 1e-3).max(1e-10),
        max_passes: 4 * s.pass_cap(problem.dims),
        ..s.clone()
    }
}

/// Returns the reference and the traced run's rows.
pub fn trace(
    problem: &Problem,
    settings: &SolverSettings,
    backend: Backend,
) -> Result<(SteadyState, SteadyState, Vec<TraceRow>)> {
    let mut st = new_stepper(backend, problem)?;
    let (reference, _) = run_to_steady(
        st.as_mut(),
        problem,
        &reference_settings(settings, problem),
        None,
        None,
    )?;
    drop(st);
    let mut st = new_stepper(backend, problem)?;
    let (run, rows) = run_to_steady(
        st.as_mut(),
        problem,
        settings,
        None,
        Some(&reference.density),
    )?;
    Ok((reference, run, rows))
}

/// Writes `rows` to `csv` and a plot to the same name with `.svg`.
pub fn write(csv: &Path, rows: &[TraceRow], title: &str) -> Result<()> {
    let mut s = String::from("step,elapsed_s,residual,error,error_all\n");
    for r in rows {
        let (e, a) = (r.error.unwrap_or(f64::NAN), r.error_all.unwrap_or(f64::NAN));
        let _ = writeln!(
            s,
            "{},{:.6},{:.6e},{e:.6e},{a:.6e}",
            r.step, r.elapsed, r.residual
        );
    }
    write_atomic(csv, s.as_bytes())?;
    let series = [
        Series {
            dots: false,
            label: "error (sampled region)",
            colour: "#c0392b",
            points: rows
                .iter()
                .map(|r| (r.elapsed, r.error.unwrap_or(0.0)))
                .collect(),
        },
        Series {
            dots: false,
            label: "error (whole lattice)",
            colour: "#e59866",
            points: rows
                .iter()
                .map(|r| (r.elapsed, r.error_all.unwrap_or(0.0)))
                .collect(),
        },
        Series {
            dots: false,
            label: "residual per step",
            colour: "#2471a3",
            points: rows.iter().map(|r| (r.elapsed, r.residual)).collect(),
        },
    ];
    let svg = log_plot(title, "seconds of stepping", "relative max-norm", &series);
    write_atomic(&csv.with_extension("svg"), svg.as_bytes())
}
