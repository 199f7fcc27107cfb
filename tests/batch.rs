//! Small problems time-stepped together as one batch (solve/batch.rs) against each solved
//! alone: the same steady states, step counts and residuals.

mod common;

use common::{omega, Rng};
use forestcl::config::SolverSettings;
use forestcl::lattice::grid::{Boundary, Dims};
use forestcl::lattice::omega::Transport;
use forestcl::solve::batch::run_batch_to_steady;
use forestcl::solve::inplace::InPlaceStepper;
use forestcl::solve::steady::SteadySolver;
use forestcl::solve::Problem;
use forestcl::solve::TimeStepping;

/// A window-like density: random matter in a ball, empty elsewhere.
fn crown(d: Dims, peak: f32, seed: u64) -> Vec<f32> {
    let mut rng = Rng(seed);
    let c = [d.nx, d.ny, d.nz].map(|n| (n as f64 - 1.0) / 2.0);
    (0..d.nodes())
        .map(|k| {
            let p = d.coords(k);
            let r2: f64 = (0..3).map(|a| ((p[a] as f64 - c[a]) / c[a]).powi(2)).sum();
            match r2 < 0.7 {
                true => peak * rng.uniform() as f32,
                false => 0.0,
            }
        })
        .collect()
}

fn members(d: Dims, ground: Option<f32>, wood: bool) -> Vec<Problem> {
    let leaf = omega(0.8, 0.15, 0.5, Transport::Absorbing);
    let bark = omega(0.1, 0.9, 0.0, Transport::Absorbing);
    [0usize, 6, 13, 3, 17]
        .into_iter()
        .enumerate()
        .map(|(k, j)| {
            let boundary = match ground {
                Some(a) => Boundary::base_over_ground(j, a),
                None => Boundary::base(j),
            };
            // Thin to dense: members converge at different steps.
            let nu = crown(d, [0.02, 0.9, 0.3, 0.6, 0.1][k], 40 + k as u64);
            let p = Problem::from_beams(d, nu, leaf.clone(), boundary, 0.9, None).unwrap();
            match wood {
                true => p
                    .with_mixture(crown(d, 1.0, 60 + k as u64), bark.clone())
                    .unwrap(),
                false => p,
            }
        })
        .collect()
}

/// The batch tests' lattice (x not a whole number of lanes) and tight stopping rules checked
/// every step, so that members converge at different steps.
fn case() -> (Dims, SolverSettings) {
    let settings = SolverSettings {
        tolerance: 2e-5,
        check_every: 1,
        ..SolverSettings::default()
    };
    (Dims::new(13, 11, 20).unwrap(), settings)
}

#[test]
fn a_batch_solves_each_member_as_it_would_be_solved_alone() {
    let (d, settings) = case();
    for (ground, wood) in [(None, false), (Some(0.3), false), (None, true)] {
        let problems = members(d, ground, wood);
        let mut alone = TimeStepping::new(common::opencl());
        let want: Vec<_> = problems
            .iter()
            .map(|p| alone.solve(p, &settings, None).unwrap())
            .collect();
        let mut stepper = InPlaceStepper::batch(&common::runtime(), &problems).unwrap();
        let got = run_batch_to_steady(&mut stepper, &problems, &settings).unwrap();
        let steps: Vec<_> = want.iter().map(|s| s.steps).collect();
        eprintln!("ground {ground:?}, wood {wood}: steps alone {steps:?}");
        assert!(
            steps.iter().any(|&s| s != steps[0]),
            "members should stop at different steps: {steps:?}"
        );
        for (m, (g, w)) in got.iter().zip(&want).enumerate() {
            let what = format!("ground {ground:?}, wood {wood}, member {m}");
            assert_eq!(g.steps, w.steps, "{what}");
            assert_eq!(g.converged, w.converged, "{what}");
            assert_eq!(g.residual, w.residual, "{what}");
            assert_eq!(g.density, w.density, "{what}: the density differs");
        }
        // Through the solver interface, reusing the batch stepper for a second batch.
        let mut solver = TimeStepping::new(common::opencl());
        for _ in 0..2 {
            let again = solver.solve_batch(&problems, &settings).unwrap();
            for (g, w) in again.iter().zip(&want) {
                assert_eq!(g.density, w.density);
            }
        }
    }
}

#[test]
fn members_that_differ_are_refused_as_one_batch() {
    let d = Dims::new(9, 9, 9).unwrap();
    let mut problems = members(d, None, false);
    let other = omega(0.5, 0.4, 0.0, Transport::Absorbing);
    problems[2] =
        Problem::from_beams(d, crown(d, 0.5, 1), other, Boundary::base(6), 0.9, None).unwrap();
    let e = InPlaceStepper::batch(&common::runtime(), &problems)
        .err()
        .expect("refused");
    assert!(e.to_string().contains("batch member"), "{e}");
    // The solver interface then solves them one by one.
    let got = TimeStepping::new(common::opencl())
        .solve_batch(&problems, &SolverSettings::default())
        .unwrap();
    assert_eq!(got.len(), problems.len());
}

/// The GPU shape of time stepping (one node per work-item, cl::shape::StepShape::Nodes) runs
/// the same arithmetic as the CPU shape's float8 lanes, on PoCL here: each member's steady
/// density agrees with the CPU shape's to 1e-6 of its largest value (scalar and vector code
/// may contract multiply-adds differently: up to 1.8e-7 measured), with and without a ground
/// and a second material, and it stops at the same step.
#[test]
fn the_gpu_step_shape_solves_batches_as_the_cpu_shape_does() {
    use forestcl::cl::shape::StepShape;
    let (d, settings) = case();
    let rt = common::runtime();
    for (ground, wood) in [(None, false), (Some(0.3), false), (None, true)] {
        let problems = members(d, ground, wood);
        let solve = |shape| {
            let mut s = InPlaceStepper::batch_shaped(&rt, &problems, shape).unwrap();
            run_batch_to_steady(&mut s, &problems, &settings).unwrap()
        };
        let (cpu, gpu) = (solve(StepShape::Lanes), solve(StepShape::Nodes));
        for (m, (c, g)) in cpu.iter().zip(&gpu).enumerate() {
            let what = format!("ground {ground:?}, wood {wood}, member {m}");
            assert_eq!(c.steps, g.steps, "{what}");
            let top = c.density.iter().cloned().fold(0.0f32, f32::max);
            let worst = c
                .density
                .iter()
                .zip(&g.density)
                .map(|(a, b)| (a - b).abs() / top)
                .fold(0.0f32, f32::max);
            assert!(worst <= 1e-6, "{what}: the shapes differ by {worst:.2e}");
        }
    }
}
