#![allow(clippy::needless_range_loop)]
//! Benchmark of the LB solver at 128^3 on this machine's OpenCL device (PoCL in CI), printed
//! beside the machine's roofline measured in the same run.
//!
//! - ms per step and MLUPs/s for several work-group shapes (median of repeated 20-step runs);
//! - seconds per base solution per band to convergence, over all 19 base solutions of the
//!   built-in crown in the green band (the slowest to converge: highest leaf albedo), with the
//!   bake's warm start, and one cold start for comparison;
//! - the roofline: a STREAM-like triad with rayon over 3 x 128 MB, and the floor it implies
//!   for one step (156 bytes per node: 19 loads, 19 stores, nu).
//!
//! Run: `cargo bench --bench lattice_step` (add `-- --quick` for steps only). Writes
//! target/bench/lattice_step.csv.

use std::time::Instant;

use forestcl::bake::warm_start;
use forestcl::config::BakeSettings;
use forestcl::lattice::d3q19::Q;
use forestcl::lattice::grid::{Boundary, Dims};
use forestcl::lattice::omega::Omega;
use forestcl::solve::opencl::{ClStepper, Collision};
use forestcl::solve::steady::run_to_steady;
use forestcl::solve::{Problem, Stepper};
use forestcl::voxels::builtin::builtin_crown;
use rayon::prelude::*;

const N: usize = 128;
const BYTES_PER_NODE: f64 = 156.0;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Triad a = b + s c over arrays far larger than the caches: GB/s counting 3 streams.
fn stream_triad() -> f64 {
    let n = 32 << 20;
    let b = vec![1.0f32; n];
    let c = vec![2.0f32; n];
    let mut a = vec![0.0f32; n];
    let mut t = Vec::new();
    for _ in 0..7 {
        let s = Instant::now();
        a.par_chunks_mut(1 << 16)
            .zip(b.par_chunks(1 << 16))
            .zip(c.par_chunks(1 << 16))
            .for_each(|((a, b), c)| {
                for i in 0..a.len() {
                    a[i] = b[i] + 3.0 * c[i];
                }
            });
        t.push(s.elapsed().as_secs_f64());
        std::hint::black_box(&a);
    }
    3.0 * 4.0 * n as f64 / median(t) / 1e9
}

fn problem(j: usize, warm: bool, settings: &BakeSettings, crown: &(Dims, Vec<f32>)) -> Problem {
    let (dims, nu) = (crown.0, crown.1.clone());
    let medium = settings.bands[1].medium().unwrap(); // green
    let omega = Omega::new(medium, settings.solver.transport, 1.0).unwrap();
    let f = if warm {
        warm_start(dims, &nu, medium.sigma_t(), j)
    } else {
        vec![0.0f32; Q * dims.nodes()]
    };
    Problem::new(dims, nu, omega, Boundary::base(j), f)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let settings = BakeSettings::default();
    let gbs = stream_triad();
    let floor_ms = BYTES_PER_NODE * (N * N * N) as f64 / (gbs * 1e9) * 1e3;
    let rt = forestcl::cl::runtime().expect("OpenCL device");
    let crown = builtin_crown(N);
    println!(
        "device: {} ({} compute units)",
        rt.info.name, rt.info.compute_units
    );
    println!(
        "roofline: triad {gbs:.1} GB/s -> floor {floor_ms:.1} ms per 128^3 step ({:.0} MLUPs/s)",
        (N * N * N) as f64 / floor_ms / 1e3
    );
    let mut csv = String::from("what,config,value,unit\n");
    csv += &format!("triad,rayon,{gbs:.2},GB/s\nfloor,128^3,{floor_ms:.2},ms/step\n");

    let p = problem(6, true, &settings, &crown);
    println!(
        "\n{:>10} {:>12} {:>10} {:>10} {:>8} {:>10}",
        "collision", "work-group", "ms/step", "MLUPs/s", "GB/s", "x floor"
    );
    let mut best = (f64::INFINITY, [0, 0]);
    let configs = [
        (Collision::Dense, [128, 1]),
        (Collision::Structured, [128, 1]),
        (Collision::Structured, [128, 2]),
        (Collision::Structured, [128, 4]),
        (Collision::Dense, [128, 1]),
        (Collision::Structured, [128, 1]),
        (Collision::Structured, [64, 2]),
    ];
    for (collision, local) in configs {
        let mut st = ClStepper::with_options(&p, Some(local), collision).unwrap();
        st.step(4).unwrap();
        st.finish().unwrap();
        let mut t = Vec::new();
        for _ in 0..7 {
            let s = Instant::now();
            st.step(20).unwrap();
            st.finish().unwrap();
            t.push(s.elapsed().as_secs_f64() / 20.0);
        }
        let ms = median(t) * 1e3;
        let mlups = (N * N * N) as f64 / ms / 1e3;
        let bw = BYTES_PER_NODE * (N * N * N) as f64 / (ms * 1e-3) / 1e9;
        let name = format!("{collision:?}").to_lowercase();
        println!(
            "{name:>10} {:>12} {ms:>10.2} {mlups:>10.1} {bw:>8.1} {:>10.2}",
            format!("{}x{}", local[0], local[1]),
            ms / floor_ms
        );
        csv += &format!("step,{name} {}x{},{ms:.3},ms/step\n", local[0], local[1]);
        if collision == Collision::Structured && ms < best.0 {
            best = (ms, local);
        }
    }
    if quick {
        write_csv(&csv);
        return;
    }

    println!(
        "\nsolves to convergence (green band, tolerance {:.0e}, best work-group {}x{}):",
        settings.solver.tolerance, best.1[0], best.1[1]
    );
    let mut secs = Vec::new();
    let mut steps = Vec::new();
    for j in 0..Q {
        // Timed from the warm start on, as a bake spends it (the density field is given).
        let s = Instant::now();
        let p = problem(j, true, &settings, &crown);
        let mut st = ClStepper::with_options(&p, Some(best.1), Collision::Structured).unwrap();
        let (state, _) = run_to_steady(&mut st, &p, &settings.solver, None, None).unwrap();
        let dt = s.elapsed().as_secs_f64();
        secs.push(dt);
        steps.push(state.steps as f64);
        csv += &format!("solve,B_{j},{dt:.3},s\n");
        assert!(state.converged, "B_{j} did not converge");
    }
    let mean = secs.iter().sum::<f64>() / secs.len() as f64;
    println!(
        "  warm start: median {:.2} s, mean {mean:.2} s per base solution; median {} steps; target 2.9 s (paper, GTX 280)",
        median(secs.clone()),
        median(steps.clone())
    );
    let s = Instant::now();
    let p = problem(6, false, &settings, &crown);
    let mut st = ClStepper::with_options(&p, Some(best.1), Collision::Structured).unwrap();
    let (cold, _) = run_to_steady(&mut st, &p, &settings.solver, None, None).unwrap();
    println!(
        "  cold start (B_6 from zero): {} steps, {:.2} s",
        cold.steps,
        s.elapsed().as_secs_f64()
    );
    csv += &format!(
        "solve_median,warm,{:.3},s\nsolve_mean,warm,{mean:.3},s\nsolve_cold,B_6,{:.3},s\n",
        median(secs),
        s.elapsed().as_secs_f64()
    );
    write_csv(&csv);
}

fn write_csv(csv: &str) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("lattice_step.csv"), csv).unwrap();
}
