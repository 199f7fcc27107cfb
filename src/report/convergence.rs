//! Error against run time for both solvers: a tightly converged run is the reference, then
//! fresh runs of time stepping and of the sweep record per step (per pass) their residual
//! (error estimate), their error against the reference and the time spent solving. Written as
//! CSV with an SVG plot beside it.

use std::fmt::Write;
use std::path::Path;

use crate::config::{Method, SolverSettings};
use crate::error::Result;
use crate::io::atomic::write_atomic;
use crate::io::svg::{log_plot, Series};
use crate::solve::problem::Problem;
use crate::solve::steady::{new_stepper, run_to_steady, Backend, SteadyState, TraceRow};
use crate::solve::sweep::{new_sweeper, run_sweeps};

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

/// One solver's traced run.
pub struct Run {
    pub method: Method,
    pub state: SteadyState,
    pub rows: Vec<TraceRow>,
}

/// The reference both runs are measured against, and the runs.
pub struct Traces {
    pub reference: SteadyState,
    /// Which solver made the reference.
    pub reference_method: Method,
    pub runs: Vec<Run>,
}

/// Traces time stepping and, on a fixed boundary, the sweep, each with `settings`, against
/// one tightly converged reference (the sweep's where it applies: it reaches a tighter fixed
/// point in f32, docs/solver.md).
pub fn trace(problem: &Problem, settings: &SolverSettings, backend: Backend) -> Result<Traces> {
    let tight = reference_settings(settings, problem);
    let sweeps = problem.boundary.values().is_some();
    let (reference, reference_method) = if sweeps {
        let mut sw = new_sweeper(&backend, problem)?;
        (
            run_sweeps(sw.as_mut(), problem, &tight, None, None)?.0,
            Method::Sweep,
        )
    } else {
        let mut st = new_stepper(&backend, problem)?;
        let r = run_to_steady(st.as_mut(), problem, &tight, None, None)?.0;
        (r, Method::TimeStepping)
    };
    // Warm-up: PoCL compiles a kernel at its first launch; neither timed run should pay it.
    let brief = SolverSettings {
        max_steps: 2,
        max_passes: 1,
        ..settings.clone()
    };
    run_to_steady(
        new_stepper(&backend, problem)?.as_mut(),
        problem,
        &brief,
        None,
        None,
    )?;
    let mut runs = Vec::new();
    let mut st = new_stepper(&backend, problem)?;
    let (state, rows) = run_to_steady(
        st.as_mut(),
        problem,
        settings,
        None,
        Some(&reference.density),
    )?;
    drop(st);
    runs.push(Run {
        method: Method::TimeStepping,
        state,
        rows,
    });
    if sweeps {
        let mut sw = new_sweeper(&backend, problem)?;
        let (state, rows) = run_sweeps(
            sw.as_mut(),
            problem,
            settings,
            None,
            Some(&reference.density),
        )?;
        runs.push(Run {
            method: Method::Sweep,
            state,
            rows,
        });
    }
    Ok(Traces {
        reference,
        reference_method,
        runs,
    })
}

/// CSV rows of one traced run (`label` first), as [`write`] lays them out.
pub fn csv_rows(label: &str, run: &Run) -> String {
    let mut s = String::new();
    let method = run.method.name();
    for r in &run.rows {
        let (e, a) = (r.error.unwrap_or(f64::NAN), r.error_all.unwrap_or(f64::NAN));
        let _ = writeln!(
            s,
            "{label},{method},{},{:.6},{:.6e},{e:.6e},{a:.6e}",
            r.step, r.elapsed, r.residual
        );
    }
    s
}

pub const CSV_HEADER: &str = "case,method,step,elapsed_s,residual,error,error_all\n";

const COLOURS: [&str; 6] = [
    "#c0392b", "#2471a3", "#1e8449", "#af601a", "#7d3c98", "#566573",
];

/// Writes `csv` and an SVG plot beside it: error (sampled region) against seconds, one line
/// per case and method, for traces of one or more cases.
pub fn write(csv: &Path, cases: &[(String, &Traces)], title: &str) -> Result<()> {
    let mut s = String::from(CSV_HEADER);
    let mut labels = Vec::new();
    let mut points = Vec::new();
    for (label, t) in cases {
        for run in &t.runs {
            s += &csv_rows(label, run);
            labels.push(format!("{label} {}", run.method.name()));
            points.push(
                run.rows
                    .iter()
                    .map(|r| (r.elapsed, r.error.unwrap_or(0.0)))
                    .collect::<Vec<_>>(),
            );
        }
    }
    write_atomic(csv, s.as_bytes())?;
    let series: Vec<Series> = labels
        .iter()
        .zip(points)
        .enumerate()
        .map(|(k, (label, points))| Series {
            dots: true,
            label,
            colour: COLOURS[k % COLOURS.len()],
            points,
        })
        .collect();
    let svg = log_plot(
        title,
        "seconds of solving",
        "error, relative max-norm",
        &series,
    );
    write_atomic(&csv.with_extension("svg"), svg.as_bytes())
}
