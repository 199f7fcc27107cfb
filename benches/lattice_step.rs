//! Benchmark of the LB solver at 128^3 on this machine's OpenCL device (PoCL here), printed
//! beside the machine's roofline measured in the same run.
//!
//! - ms per step and MLUPs/s of the push kernels (dense and structured collision) and the
//!   in-place kernel, for several work-group shapes (median of 7 runs of 20 steps; each configuration measured twice,
//!   interleaved, since the machine is shared and noisy);
//! - seconds per base solution per band to convergence, over all 19 base solutions of the
//!   built-in crown in the green band (the slowest band to converge: highest leaf albedo),
//!   with the bake's warm start and stepper reuse, and one cold start for comparison;
//! - error against run time: for B_0 and B_6, steps, seconds and the error each tolerance leaves
//!   against a run 1000 x tighter;
//! - the roofline: a STREAM-like triad with rayon over 3 x 128 MB, and the floor it implies for
//!   one step (156 bytes per node: 19 loads, 19 stores, nu), also with write-allocate reads
//!   counted, which the push kernel pays (232 bytes per node) and the in-place kernel does not.
//!
//! - subnormals: a dense absorbing lattice (the issue's `lattice run --size 128 --sigma-s 0.3
//!   --sigma-a 0.7 --source ambient`) whose interior decays into the subnormal range, timed
//!   at step 40 and step 400 with subnormals flushed (the default build) and kept (a child
//!   process built with FORESTCL_KEEP_SUBNORMALS), and the two densities compared;
//!
//! Run: `cargo bench --bench lattice_step` (add `-- --quick` for the step timings only).
//! Writes target/bench/lattice_step.csv.

#![allow(clippy::needless_range_loop)]

mod common;

use std::time::Instant;

use common::{median, stream_triad};

use forestcl::config::{BakeSettings, SolverSettings};
use forestcl::lattice::d3q19::Q;
use forestcl::lattice::grid::{Boundary, Dims};
use forestcl::lattice::omega::{Medium, Omega, Transport};
use forestcl::scene::optics::BARK_ALBEDO;
use forestcl::solve::inplace::InPlaceStepper;
use forestcl::solve::opencl::{ClStepper, Collision};
use forestcl::solve::steady::{relative_error, relative_error_in};
use forestcl::solve::uncollided::uncollided_start;
use forestcl::solve::{Problem, SteadySolver, Stepper, TimeStepping};
use forestcl::voxels::builtin::builtin_crown;

const N: usize = 128;
const BYTES_PER_NODE: f64 = 156.0;

fn problem(j: usize, warm: bool, settings: &BakeSettings, crown: &(Dims, Vec<f32>)) -> Problem {
    let (dims, nu) = (crown.0, crown.1.clone());
    let medium = settings.bands[1].medium().unwrap(); // green
    let omega = Omega::new(medium, settings.solver.transport, 1.0).unwrap();
    let f = if warm {
        uncollided_start(dims, &nu, medium.sigma_t(), &Boundary::base(j))
    } else {
        vec![0.0f32; Q * dims.nodes()]
    };
    Problem::new(dims, nu, omega, Boundary::base(j), f)
}

/// Set in the child that measures the subnormal case without flushing; holds the path it writes
/// its density to.
const SUBNORMAL_CHILD: &str = "LATTICE_STEP_SUBNORMAL_CHILD";

/// What `subnormal_run` measured: ms per step around step 40 and step 400, the subnormal values
/// in the final state, and the final density.
struct SubnormalRun {
    ms_40: f64,
    ms_400: f64,
    subnormal: usize,
    rho: Vec<f32>,
}

/// 400 steps of the dense absorbing lattice from zero, in chunks of 10, each timed.
fn subnormal_run() -> SubnormalRun {
    let dims = Dims::cube(N).unwrap();
    let medium = Medium::new(0.3, 0.7, 0.0).unwrap();
    let omega = Omega::new(medium, Transport::Absorbing, 1.0).unwrap();
    let p = Problem::new(
        dims,
        vec![1.0; dims.nodes()],
        omega,
        Boundary::base(0),
        vec![0.0; Q * dims.nodes()],
    );
    let mut st = InPlaceStepper::new(&common::runtime(), &p).unwrap();
    let mut chunk_ms = Vec::new();
    for _ in 0..40 {
        let s = Instant::now();
        st.step(10).unwrap();
        st.finish().unwrap();
        chunk_ms.push(s.elapsed().as_secs_f64() * 1e3 / 10.0);
    }
    let state = st.state().unwrap();
    SubnormalRun {
        // Steps 21-60 and 361-400.
        ms_40: median(chunk_ms[2..6].to_vec()),
        ms_400: median(chunk_ms[36..40].to_vec()),
        subnormal: state.iter().filter(|v| v.is_subnormal()).count(),
        rho: st.density(1).unwrap(),
    }
}

/// The subnormal section: this process (flushed) against a child built to keep them.
fn subnormal_section(csv: &mut String) {
    let flushed = subnormal_run();
    let dir = tempfile::tempdir().unwrap();
    let rho_path = dir.path().join("rho.npy");
    let child = std::process::Command::new(std::env::current_exe().unwrap())
        .env(SUBNORMAL_CHILD, &rho_path)
        .env(forestcl::cl::program::KEEP_SUBNORMALS_ENV, "1")
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&child.stdout);
    let line = out
        .lines()
        .find_map(|l| l.strip_prefix("SUBNORMAL "))
        .unwrap_or_else(|| panic!("child: {out}{}", String::from_utf8_lossy(&child.stderr)));
    let v: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
    let (_, kept_rho) = forestcl::io::npy::read_f32(&rho_path).unwrap();
    let scale = kept_rho.iter().fold(0.0f32, |m, &x| m.max(x.abs())) as f64;
    let diff = flushed
        .rho
        .iter()
        .zip(&kept_rho)
        .fold(0.0f64, |m, (&a, &b)| m.max((a as f64 - b as f64).abs()))
        / scale;
    println!(
        "\nsubnormals: 128^3, sigma_s 0.3, sigma_a 0.7, ambient, from zero (in place, 128x4):"
    );
    println!(
        "{:>10} {:>14} {:>14} {:>10} {:>22}",
        "build", "ms/step @40", "ms/step @400", "@400/@40", "subnormal f_i @400"
    );
    for (name, ms40, ms400, sub) in [
        (
            "flushed",
            flushed.ms_40,
            flushed.ms_400,
            flushed.subnormal as f64,
        ),
        ("kept", v[0], v[1], v[2]),
    ] {
        println!(
            "{name:>10} {ms40:>14.2} {ms400:>14.2} {:>10.2} {sub:>22.0}",
            ms400 / ms40
        );
        *csv += &format!(
            "subnormal,{name} @40,{ms40:.3},ms/step\nsubnormal,{name} @400,{ms400:.3},ms/step\nsubnormal,{name} count @400,{sub:.0},values\n"
        );
    }
    println!("density, flushed against kept: max |difference| / max {diff:.2e}");
    *csv += &format!("subnormal,density max rel difference,{diff:.3e},1\n");
}

fn main() {
    if let Some(path) = std::env::var_os(SUBNORMAL_CHILD) {
        let r = subnormal_run();
        forestcl::io::npy::write_f32(std::path::Path::new(&path), &[N, N, N], &r.rho).unwrap();
        println!("SUBNORMAL {} {} {}", r.ms_40, r.ms_400, r.subnormal);
        return;
    }
    let quick = std::env::args().any(|a| a == "--quick");
    let settings = BakeSettings::default();
    let gbs = stream_triad();
    let nodes = (N * N * N) as f64;
    let floor_ms = BYTES_PER_NODE * nodes / (gbs * 1e9) * 1e3;
    let rt = common::runtime();
    let crown = builtin_crown(N);
    println!(
        "device: {} ({} compute units)",
        rt.info.name, rt.info.compute_units
    );
    println!(
        "roofline: triad {gbs:.1} GB/s -> floor {floor_ms:.1} ms per 128^3 step ({:.0} MLUPs/s)",
        nodes / floor_ms / 1e3
    );
    // The triad's store also reads its line first (write-allocate): it moves 16 bytes per 12
    // counted. The in-place kernel has no such reads; the push kernel adds 76 bytes of them.
    let real = gbs * 16.0 / 12.0;
    println!(
        "  with write-allocate counted: {real:.1} GB/s; floor {:.1} ms in place (156 B/node), {:.1} ms push (232 B/node)",
        BYTES_PER_NODE * nodes / (real * 1e9) * 1e3,
        232.0 * nodes / (real * 1e9) * 1e3
    );
    let mut csv = String::from("what,config,value,unit\n");
    csv += &format!("triad,rayon,{gbs:.2},GB/s\nfloor,128^3,{floor_ms:.2},ms/step\n");

    let p = problem(6, true, &settings, &crown);
    // Leaf and wood on every node (a quarter of interactions with bark): the _mixed kernels.
    let bark = Medium::new(BARK_ALBEDO, 1.0 - BARK_ALBEDO, -4.0 / 9.0).unwrap();
    let mixed = p
        .clone()
        .with_mixture(
            vec![0.25; p.dims.nodes()],
            Omega::new(bark, settings.solver.transport, 1.0).unwrap(),
        )
        .unwrap();
    println!(
        "\n{:>20} {:>12} {:>10} {:>10} {:>8} {:>10}",
        "kernel", "work-group", "ms/step", "MLUPs/s", "GB/s", "x floor"
    );
    // (name, collision, work-group in nodes, in place?)
    let configs = [
        ("in-place leaf+wood", Collision::Structured, [128, 4], true),
        ("push dense", Collision::Dense, [128, 1], false),
        ("push structured", Collision::Structured, [128, 1], false),
        ("push structured", Collision::Structured, [128, 4], false),
        ("in-place structured", Collision::Structured, [128, 1], true),
        ("in-place structured", Collision::Structured, [128, 2], true),
        ("in-place structured", Collision::Structured, [128, 4], true),
    ];
    let mut runs: Vec<Vec<f64>> = vec![Vec::new(); configs.len()];
    for _round in 0..2 {
        for (k, &(name, collision, local, in_place)) in configs.iter().enumerate() {
            let q = if name.contains("wood") { &mixed } else { &p };
            let mut st: Box<dyn Stepper> = if in_place {
                Box::new(
                    InPlaceStepper::with_local_size(&common::runtime(), q, Some(local)).unwrap(),
                )
            } else {
                Box::new(
                    ClStepper::with_options(&common::runtime(), &p, Some(local), collision)
                        .unwrap(),
                )
            };
            st.step(4).unwrap();
            st.finish().unwrap();
            for _ in 0..7 {
                let s = Instant::now();
                st.step(20).unwrap();
                st.finish().unwrap();
                runs[k].push(s.elapsed().as_secs_f64() / 20.0);
            }
        }
    }
    let mut best = [f64::INFINITY; 2];
    for (k, &(name, _, local, in_place)) in configs.iter().enumerate() {
        let ms = median(runs[k].clone()) * 1e3;
        let wg = format!("{}x{}", local[0], local[1]);
        println!(
            "{name:>20} {wg:>12} {ms:>10.2} {:>10.1} {:>8.1} {:>10.2}",
            nodes / ms / 1e3,
            BYTES_PER_NODE * nodes / (ms * 1e-3) / 1e9,
            ms / floor_ms
        );
        csv += &format!("step,{name} {wg},{ms:.3},ms/step\n");
        if name.contains("structured") {
            let b = &mut best[in_place as usize];
            *b = b.min(ms);
        }
    }
    let dense = median(runs[1].clone()) * 1e3;
    println!(
        "leaf+wood / one material in-place step time (128x4): {:.2}",
        median(runs[0].clone()) / median(runs[configs.len() - 1].clone())
    );
    println!(
        "best push structured / push dense step time: {:.2}",
        best[0] / dense
    );
    println!(
        "best in-place / best push structured step time: {:.2}",
        best[1] / best[0]
    );
    subnormal_section(&mut csv);
    if quick {
        write_csv(&csv);
        return;
    }

    println!(
        "\nsolves to convergence (green band, tolerance {:.0e}, default work-group, one stepper reused as in a bake):",
        settings.solver.tolerance
    );
    let mut solver = TimeStepping::new(common::opencl());
    let mut secs = Vec::new();
    let mut steps = Vec::new();
    for j in 0..Q {
        // Timed from the warm start on, as a bake spends it (the density field is given).
        let s = Instant::now();
        let p = problem(j, true, &settings, &crown);
        let state = solver.solve(&p, &settings.solver, None).unwrap();
        let dt = s.elapsed().as_secs_f64();
        secs.push(dt);
        steps.push(state.steps as f64);
        csv += &format!("solve,B_{j},{dt:.3},s\n");
        assert!(state.converged, "B_{j} did not converge");
    }
    let mean = secs.iter().sum::<f64>() / secs.len() as f64;
    let med = median(secs.clone());
    println!(
        "  warm start: median {med:.2} s, mean {mean:.2} s per base solution; median {} steps; target <= 2.9 s (paper, GTX 280)",
        median(steps)
    );
    let s = Instant::now();
    let p = problem(6, false, &settings, &crown);
    let cold = solver.solve(&p, &settings.solver, None).unwrap();
    let cold_s = s.elapsed().as_secs_f64();
    println!(
        "  cold start (B_6 from zero): {} steps, {cold_s:.2} s",
        cold.steps
    );
    csv += &format!(
        "solve_median,warm,{med:.3},s\nsolve_mean,warm,{mean:.3},s\nsolve_cold,B_6,{cold_s:.3},s\n"
    );

    println!("\nerror against run time (max-norm error relative to the field's maximum, vs a run 1000 x tighter):");
    println!(
        "{:>6} {:>10} {:>7} {:>9} {:>14} {:>14}",
        "B_j", "tolerance", "steps", "seconds", "error sampled", "error all"
    );
    for j in [0, 6] {
        let p = problem(j, true, &settings, &crown);
        let tight = SolverSettings {
            tolerance: settings.solver.tolerance * 1e-3,
            max_steps: 4096,
            ..settings.solver.clone()
        };
        let reference = solver.solve(&p, &tight, None).unwrap();
        let region = p.sampled_region();
        for tol in [1e-4, 3e-5, 1e-5, 3e-6] {
            let st = SolverSettings {
                tolerance: tol,
                ..settings.solver.clone()
            };
            let s = Instant::now();
            let r = solver.solve(&p, &st, None).unwrap();
            let dt = s.elapsed().as_secs_f64();
            let err = relative_error_in(&r.density, &reference.density, region.as_deref());
            let all = relative_error(&r.density, &reference.density);
            println!(
                "{:>6} {tol:>10.0e} {:>7} {dt:>9.2} {err:>14.2e} {all:>14.2e}",
                format!("B_{j}"),
                r.steps
            );
            csv += &format!(
                "error,B_{j} tol {tol:.0e} steps {} s {dt:.2} all {all:.3e},{err:.3e},relative\n",
                r.steps
            );
        }
    }
    write_csv(&csv);
}

fn write_csv(csv: &str) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("lattice_step.csv"), csv).unwrap();
}
