//! The OpenCL kernel against the plain-Rust reference on small random heterogeneous lattices:
//! both transport variants, g != 0, all 19 boundary conditions and the periodic lattice.
//! Tolerance: 1e-5 of the field's maximum after 12 steps (f32 rounding, with PoCL contracting
//! a*b+c into FMAs where Rust does not).

mod common;

use common::{omega, random_problem, rel_max_diff};
use forestcl::lattice::grid::{Boundary, Dims};
use forestcl::lattice::omega::Transport;
use forestcl::solve::opencl::ClStepper;
use forestcl::solve::reference::ReferenceStepper;
use forestcl::solve::{Problem, Stepper};

const TOL: f64 = 1e-5;
const STEPS: usize = 12;

fn compare(problem: &Problem, what: &str) {
    let mut cl = ClStepper::new(&common::runtime(), problem).unwrap();
    let mut rf = ReferenceStepper::new(problem);
    cl.step(STEPS).unwrap();
    rf.step(STEPS).unwrap();
    let (a, b) = (cl.state().unwrap(), rf.state().unwrap());
    assert!(
        a.iter().all(|v| v.is_finite() && *v >= 0.0),
        "{what}: non-finite or negative value"
    );
    let d = rel_max_diff(&a, &b);
    assert!(
        d < TOL,
        "{what}: kernel and reference differ by {d:.3e} (tolerance {TOL:.0e})"
    );
    let (ra, rb) = (cl.density(0).unwrap(), rf.density(0).unwrap());
    assert!(rel_max_diff(&ra, &rb) < TOL, "{what}: densities differ");
}

#[test]
fn all_boundary_conditions_both_variants_anisotropic() {
    // Non-cubic, odd sizes catch index mix-ups between axes.
    let dims = Dims::new(9, 7, 6).unwrap();
    for transport in [Transport::Seed, Transport::Absorbing] {
        let o = omega(0.55, 0.35, 0.6, transport);
        for j in 0..19 {
            let p = random_problem(dims, o.clone(), Boundary::base(j), 100 + j as u64);
            compare(&p, &format!("{transport:?} B_{j}"));
        }
    }
}

#[test]
fn periodic_lattice_both_variants() {
    let dims = Dims::new(8, 5, 11).unwrap();
    for (k, transport) in [Transport::Seed, Transport::Absorbing]
        .into_iter()
        .enumerate()
    {
        for g in [-0.7, 0.0, 0.9] {
            let p = random_problem(
                dims,
                omega(0.6, 0.2, g, transport),
                Boundary::Periodic,
                7 + k as u64,
            );
            compare(&p, &format!("{transport:?} periodic g={g}"));
        }
    }
}

#[test]
fn larger_lattice_with_vector_wide_rows() {
    // 64 wide: the kernel runs full vector lanes; fixed values on an irregular boundary.
    let dims = Dims::new(64, 10, 9).unwrap();
    let mut bc = [0.0f32; 19];
    for (i, v) in bc.iter_mut().enumerate() {
        *v = 0.05 * i as f32;
    }
    let p = random_problem(
        dims,
        omega(0.3, 0.6, -0.4, Transport::Seed),
        Boundary::Fixed(bc),
        99,
    );
    compare(&p, "64-wide fixed");
}

#[test]
fn dense_baseline_kernel_matches_too() {
    use forestcl::solve::opencl::Collision;
    let dims = Dims::new(10, 8, 7).unwrap();
    for j in [0, 3, 12] {
        let p = random_problem(
            dims,
            omega(0.5, 0.4, -0.3, Transport::Seed),
            Boundary::base(j),
            40 + j as u64,
        );
        let mut cl =
            ClStepper::with_options(&common::runtime(), &p, None, Collision::Dense).unwrap();
        let mut rf = ReferenceStepper::new(&p);
        cl.step(STEPS).unwrap();
        rf.step(STEPS).unwrap();
        let d = rel_max_diff(&cl.state().unwrap(), &rf.state().unwrap());
        assert!(d < TOL, "dense B_{j}: {d:.3e}");
    }
    let p = random_problem(
        dims,
        omega(0.5, 0.4, 0.0, Transport::Seed),
        Boundary::Periodic,
        1,
    );
    assert!(ClStepper::with_options(&common::runtime(), &p, None, Collision::Dense).is_err());
}

#[test]
fn fused_sampling_matches_the_separate_density_pass() {
    let dims = Dims::new(19, 9, 8).unwrap(); // nx not a multiple of the 8 lanes
    for (first, t) in [(0, Transport::Seed), (1, Transport::Absorbing)] {
        let p = random_problem(dims, omega(0.6, 0.3, 0.2, t), Boundary::base(9), 77);
        let mut cl = ClStepper::new(&common::runtime(), &p).unwrap();
        let mut rf = ReferenceStepper::new(&p);
        let a = cl.step_and_sample(6, first).unwrap();
        let b = rf.step_and_sample(6, first).unwrap();
        assert!(rel_max_diff(&a, &b) < TOL, "sampled density differs");
        assert_eq!((cl.steps_taken(), rf.steps_taken()), (6, 6));
        compare_states(&mut cl, &mut rf, "after sampling");
    }
}

fn compare_states(cl: &mut ClStepper, rf: &mut ReferenceStepper, what: &str) {
    let d = rel_max_diff(&cl.state().unwrap(), &rf.state().unwrap());
    assert!(d < TOL, "{what}: {d:.3e}");
}

#[test]
fn a_reset_stepper_equals_a_fresh_one() {
    use forestcl::solve::Stepper;
    let dims = Dims::new(16, 9, 7).unwrap();
    let a = random_problem(
        dims,
        omega(0.6, 0.3, 0.5, Transport::Absorbing),
        Boundary::base(3),
        5,
    );
    let b = random_problem(
        dims,
        omega(0.2, 0.7, -0.5, Transport::Seed),
        Boundary::base(16),
        6,
    );
    let mut reused = ClStepper::new(&common::runtime(), &a).unwrap();
    reused.step(7).unwrap();
    assert!(reused.reset(&b).unwrap());
    let mut fresh = ClStepper::new(&common::runtime(), &b).unwrap();
    reused.step(5).unwrap();
    fresh.step(5).unwrap();
    assert_eq!(reused.state().unwrap(), fresh.state().unwrap());
    let p = random_problem(
        dims,
        omega(0.2, 0.7, 0.0, Transport::Seed),
        Boundary::Periodic,
        6,
    );
    assert!(
        !reused.reset(&p).unwrap(),
        "a periodic problem needs another kernel"
    );
}

#[test]
fn in_place_update_matches_the_reference_at_odd_and_even_steps() {
    use forestcl::cl::shape::StepShape;
    use forestcl::solve::inplace::InPlaceStepper;
    let dims = Dims::new(13, 8, 7).unwrap(); // nx not a multiple of the 8 lanes
    for transport in [Transport::Seed, Transport::Absorbing] {
        let o = omega(0.55, 0.35, 0.6, transport);
        for j in 0..19 {
            let p = random_problem(dims, o.clone(), Boundary::base(j), 300 + j as u64);
            let mut ip = InPlaceStepper::new(&common::runtime(), &p).unwrap();
            let mut rf = ReferenceStepper::new(&p);
            // The GPU shape (one node per work-item) against the reference too.
            let mut gpu = InPlaceStepper::batch_shaped(
                &common::runtime(),
                std::slice::from_ref(&p),
                StepShape::Nodes,
            )
            .unwrap();
            gpu.step(8).unwrap();
            let mut rf8 = ReferenceStepper::new(&p);
            rf8.step(8).unwrap();
            let d = rel_max_diff(&gpu.state().unwrap(), &rf8.state().unwrap());
            assert!(
                d < TOL,
                "{transport:?} B_{j}, GPU shape: state differs by {d:.3e}"
            );
            for steps in [1, 2, 5] {
                ip.step(steps).unwrap();
                rf.step(steps).unwrap();
                let what = format!("{transport:?} B_{j} after {} steps", rf.steps_taken());
                let d = rel_max_diff(&ip.state().unwrap(), &rf.state().unwrap());
                assert!(d < TOL, "{what}: state differs by {d:.3e}");
                for first in [0, 1] {
                    let d = rel_max_diff(&ip.density(first).unwrap(), &rf.density(first).unwrap());
                    assert!(d < TOL, "{what}: density differs by {d:.3e}");
                }
            }
            for steps in [3, 4] {
                let a = ip.step_and_sample(steps, 1).unwrap();
                let b = rf.step_and_sample(steps, 1).unwrap();
                assert!(
                    rel_max_diff(&a, &b) < TOL,
                    "{transport:?} B_{j}: sampled density differs"
                );
            }
            assert!(ip.reset(&p).unwrap());
            ip.step(3).unwrap();
            let mut fresh = ReferenceStepper::new(&p);
            fresh.step(3).unwrap();
            assert!(
                rel_max_diff(&ip.state().unwrap(), &fresh.state().unwrap()) < TOL,
                "after reset"
            );
        }
    }
}

#[test]
fn two_material_nodes_match_the_reference_and_their_limits() {
    use forestcl::solve::inplace::InPlaceStepper;
    let dims = Dims::new(13, 8, 7).unwrap();
    let mut rng = common::Rng(41);
    for transport in [Transport::Seed, Transport::Absorbing] {
        let (leaf, wood) = (
            omega(0.29, 0.71, 0.05, transport),
            omega(0.2, 0.8, -4.0 / 9.0, transport),
        );
        for j in [0, 5, 14] {
            let base = random_problem(dims, leaf.clone(), Boundary::base(j), 500 + j as u64);
            let share = common::field(&mut rng, dims.nodes(), 0.0, 1.0);
            let p = base.clone().with_mixture(share, wood.clone()).unwrap();
            let mut ip = InPlaceStepper::new(&common::runtime(), &p).unwrap();
            let mut rf = ReferenceStepper::new(&p);
            for steps in [1, 4] {
                ip.step(steps).unwrap();
                rf.step(steps).unwrap();
                let d = rel_max_diff(&ip.state().unwrap(), &rf.state().unwrap());
                assert!(
                    d < TOL,
                    "{transport:?} B_{j} mixed: state differs by {d:.3e}"
                );
            }
            // Share 1 everywhere is the second material alone; share 0 the first alone.
            for (s, alone) in [(1.0f32, &wood), (0.0, &leaf)] {
                let all = base
                    .clone()
                    .with_mixture(vec![s; dims.nodes()], wood.clone())
                    .unwrap();
                let mut single = base.clone();
                single.omega = alone.clone();
                let mut a = InPlaceStepper::new(&common::runtime(), &all).unwrap();
                let mut b = ReferenceStepper::new(&single);
                a.step(6).unwrap();
                b.step(6).unwrap();
                let d = rel_max_diff(&a.state().unwrap(), &b.state().unwrap());
                assert!(d < TOL, "share {s}: differs from one material by {d:.3e}");
            }
        }
    }
    let p = random_problem(
        dims,
        omega(0.5, 0.5, 0.0, Transport::Seed),
        Boundary::base(1),
        3,
    );
    assert!(p
        .clone()
        .with_mixture(
            vec![1.5; dims.nodes()],
            omega(0.2, 0.8, 0.0, Transport::Seed)
        )
        .is_err());
    assert!(p
        .with_mixture(
            vec![0.5; dims.nodes()],
            omega(0.2, 0.8, 0.0, Transport::Absorbing)
        )
        .is_err());
}

/// Light decaying through a dense absorbing lattice reaches the subnormal range. The kernels
/// are built to flush subnormals to zero (some x86 cores run many times slower on them); the
/// reference keeps them. The kernel's state holds none, and agrees with the reference to the
/// usual tolerance.
#[test]
fn subnormals_are_flushed_without_changing_the_result() {
    let dims = Dims::cube(44).unwrap();
    let p = Problem::new(
        dims,
        vec![1.0; dims.nodes()],
        omega(0.01, 0.98, 0.0, Transport::Absorbing),
        Boundary::base(0),
        vec![0.0; forestcl::lattice::d3q19::Q * dims.nodes()],
    );
    let mut cl = forestcl::solve::inplace::InPlaceStepper::new(&common::runtime(), &p).unwrap();
    let mut rf = ReferenceStepper::new(&p);
    cl.step(24).unwrap();
    rf.step(24).unwrap();
    let (a, b) = (cl.state().unwrap(), rf.state().unwrap());
    let subnormal = |v: &[f32]| v.iter().filter(|x| x.is_subnormal()).count();
    assert!(
        subnormal(&b) > 1000,
        "the case must reach subnormals: {}",
        subnormal(&b)
    );
    assert_eq!(subnormal(&a), 0, "the kernels keep subnormals");
    let d = rel_max_diff(&a, &b);
    assert!(d < TOL, "kernel and reference differ by {d:.3e}");
}
