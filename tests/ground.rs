//! The ground as the lattice's bottom face (lattice::grid::Boundary::Ground): exact answers in
//! empty space, the in-place kernel against the plain-Rust reference, and what a bake over a
//! ground holds. Tolerances: 1e-5 of the field's maximum (f32 rounding, FMA contraction).

mod common;

use common::{omega, random_problem, rel_max_diff};
use forestcl::lattice::d3q19::{C, Q, W};
use forestcl::lattice::grid::{Boundary, Dims};
use forestcl::lattice::omega::Transport;
use forestcl::solve::inplace::InPlaceStepper;
use forestcl::solve::reference::ReferenceStepper;
use forestcl::solve::{Problem, Stepper};

const TOL: f64 = 1e-5;

/// Values of `f` (compact SoA) at nodes above the ground layer.
fn above_ground(d: Dims, f: &[f32], fields: usize) -> Vec<f32> {
    let (n, plane) = (d.nodes(), d.nx * d.ny);
    (0..fields)
        .flat_map(|i| f[i * n + plane..(i + 1) * n].to_vec())
        .collect()
}

/// Uniform sky `f_i = w_i` entering from above and the sides, nothing from below: the ground's
/// own emission is the only upward light.
fn sky_over_ground(a: f32) -> Boundary {
    let mut bc = [0.0f32; Q];
    for i in 1..Q {
        if C[i][2] <= 0 {
            bc[i] = W[i] as f32;
        }
    }
    Boundary::Ground { bc, albedo: a }
}

fn empty(d: Dims, b: Boundary) -> Problem {
    let o = omega(0.5, 0.3, 0.0, Transport::Absorbing);
    Problem::new(d, vec![0.0; d.nodes()], o, b, vec![0.0; Q * d.nodes()])
}

#[test]
fn empty_lattice_over_a_ground_sends_up_albedo_times_the_weights() {
    // F = sum of the downward w_i = 1/4, so the ground sends up 4 a F w_j = a w_j: exact.
    let d = Dims::new(17, 16, 9).unwrap();
    for a in [0.0f32, 0.3, 1.0] {
        let p = empty(d, sky_over_ground(a));
        let mut ip = InPlaceStepper::new(&common::runtime(), &p).unwrap();
        let mut rf = ReferenceStepper::new(&p);
        ip.step(40).unwrap();
        rf.step(40).unwrap();
        for (who, f) in [
            ("kernel", ip.state().unwrap()),
            ("reference", rf.state().unwrap()),
        ] {
            let n = d.nodes();
            // Nodes whose upward light came from ground nodes off the side faces.
            for z in 1..d.nz - 1 {
                for y in z + 1..d.ny - 1 - z {
                    for x in z + 1..d.nx - 1 - z {
                        let k = d.index(x, y, z);
                        for i in 1..Q {
                            let want = if C[i][2] > 0 {
                                a * W[i] as f32
                            } else {
                                W[i] as f32
                            };
                            let got = f[i * n + k];
                            assert!(
                                (got - want).abs() < 1e-6,
                                "{who}, a = {a}: f_{i} at ({x}, {y}, {z}) is {got}, exact {want}"
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn a_white_ground_under_a_uniform_sky_makes_the_field_uniform() {
    // At a = 1 with the open-field reflection on the held faces (base_over_ground of a
    // w-weighted sky), every node sees f_i = w_i in every direction.
    let d = Dims::new(12, 12, 10).unwrap();
    let mut bc = [0.0f32; Q];
    for (i, v) in bc.iter_mut().enumerate().skip(1) {
        *v = W[i] as f32; // upward: 4 a F0 w_i with F0 = 1/4
    }
    let p = empty(d, Boundary::Ground { bc, albedo: 1.0 });
    let mut ip = InPlaceStepper::new(&common::runtime(), &p).unwrap();
    ip.step(30).unwrap();
    let f = ip.state().unwrap();
    let n = d.nodes();
    for k in d.nx * d.ny..n {
        for i in 1..Q {
            assert!(
                (f[i * n + k] - W[i] as f32).abs() < 1e-6,
                "f_{i} at node {k}"
            );
        }
    }
}

#[test]
fn open_field_boundary_values_conserve_the_reflected_flux() {
    for j in [0usize, 6, 12, 1] {
        for a in [0.0f32, 0.25, 1.0] {
            let b = Boundary::base_over_ground(j, a);
            let bc = b.values().unwrap();
            let down: f32 = (1..Q).filter(|&i| C[i][2] < 0).map(|i| bc[i]).sum();
            let up: f32 = (1..Q)
                .filter(|&i| C[i][2] > 0 && i != j)
                .map(|i| bc[i] * C[i][2] as f32)
                .sum();
            assert!(
                (up - a * down).abs() < 1e-6,
                "B_{j}, a = {a}: up {up}, a F {}",
                a * down
            );
            assert_eq!(b.ground(), Some(a));
        }
    }
    // B_0 sees no sky from below the ground.
    let bc = *Boundary::base_over_ground(0, 0.0).values().unwrap();
    assert!((1..Q).all(|i| (C[i][2] > 0) == (bc[i] == 0.0)));
}

#[test]
fn in_place_kernel_matches_the_reference_over_a_ground() {
    let dims = Dims::new(13, 9, 8).unwrap(); // nx not a multiple of the 8 lanes
    let mut rng = common::Rng(7);
    for transport in [Transport::Seed, Transport::Absorbing] {
        let (leaf, wood) = (
            omega(0.55, 0.35, 0.6, transport),
            omega(0.2, 0.8, -4.0 / 9.0, transport),
        );
        for (j, a) in [(0usize, 0.3f32), (6, 0.12), (14, 1.0), (5, 0.5)] {
            let b = Boundary::base_over_ground(j, a);
            let mut p = random_problem(dims, leaf.clone(), b, 900 + j as u64);
            if j == 14 {
                let share = common::field(&mut rng, dims.nodes(), 0.0, 1.0);
                p = p.with_mixture(share, wood.clone()).unwrap();
            }
            let mut ip = InPlaceStepper::new(&common::runtime(), &p).unwrap();
            let mut rf = ReferenceStepper::new(&p);
            for steps in [1, 2, 5, 8] {
                ip.step(steps).unwrap();
                rf.step(steps).unwrap();
                let what = format!(
                    "{transport:?} B_{j} a = {a} after {} steps",
                    rf.steps_taken()
                );
                let (s, t) = (ip.state().unwrap(), rf.state().unwrap());
                assert!(s.iter().all(|v| v.is_finite()), "{what}: not finite");
                let dd = rel_max_diff(&above_ground(dims, &s, Q), &above_ground(dims, &t, Q));
                assert!(dd < TOL, "{what}: state differs by {dd:.3e}");
                let (r, q) = (ip.density(1).unwrap(), rf.density(1).unwrap());
                let dd = rel_max_diff(&above_ground(dims, &r, 1), &above_ground(dims, &q, 1));
                assert!(dd < TOL, "{what}: density differs by {dd:.3e}");
            }
            assert!(ip.reset(&p).unwrap());
        }
    }
}

#[test]
fn a_bake_over_a_ground_holds_the_open_field_exactly() {
    // Empty lattice over a ground of albedo a, which the lattice emits with a' = 9/5 a
    // (bake::GROUND_READ_GAIN): B_0 (horizon directions at 1/2) has density 5 + 8/2 + 5a' and
    // flux (0, 0, 5a' - 5); the scattered part of a downward beam is the ground's reflection,
    // density a' and flux (0, 0, a').
    use forestcl::bake::{bake, BakeInput};
    use forestcl::config::BakeSettings;
    use forestcl::solve::TimeStepping;
    let dims = Dims::new(12, 11, 10).unwrap();
    let a = 0.3;
    let input = BakeInput::empty(dims);
    let settings = BakeSettings {
        size: 12,
        moments: true,
        ground_albedo: Some(vec![a; 3]),
        ..BakeSettings::default()
    };
    let b = bake(
        &input,
        &settings,
        &mut TimeStepping::new(common::opencl()),
        |_| {},
    )
    .unwrap();
    assert_eq!(
        b.header.ground,
        Some(vec![a; 3]),
        "the header keeps the ground's own albedo"
    );
    // What shading reads of the ground's light on either side of a leaf (5/18 of the density)
    // is what a Lambertian ground of exitance a F puts on either side of a randomly oriented
    // leaf, a F / 2 (F = 1: a beam of unit density descends one cell per step).
    let a_lattice = forestcl::bake::lattice_ground_albedo(a);
    assert!((5.0 / 18.0 * a_lattice - a / 2.0).abs() < 1e-12);
    let a = a_lattice as f32;
    for (j, rho, jz) in [
        (0usize, 9.0 + 5.0 * a, 5.0 * a - 5.0),
        (6, a, a),
        (12, a, a),
    ] {
        let f = b.field(j, 1).unwrap();
        let m: Vec<&[f32]> = (0..3).map(|k| b.moment(j, 1, k).unwrap()).collect();
        for z in 1..dims.nz - 1 {
            for y in 1..dims.ny - 1 {
                for x in 1..dims.nx - 1 {
                    let k = dims.index(x, y, z);
                    let got = [f[k], m[0][k], m[1][k], m[2][k]];
                    let want = [rho, 0.0, 0.0, jz];
                    assert!(
                        got.iter().zip(&want).all(|(g, w)| (g - w).abs() < 1e-5),
                        "B_{j} at ({x}, {y}, {z}): {got:?}, exact {want:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_bakes_bottom_layer_holds_what_the_open_ground_received() {
    // bake::ground: under open sky every ground node receives the five downward directions
    // at 1 (F = 5), and of a downward beam nothing but the beam itself, which a bake of
    // scattered light leaves out (F = 0); both transports, both steady solvers.
    use forestcl::bake::{bake, BakeInput};
    use forestcl::config::{BakeSettings, Method, SolverSettings};
    use forestcl::solve::steady::SteadySolver;
    use forestcl::solve::sweep::TransportSweep;
    use forestcl::solve::TimeStepping;
    let dims = Dims::new(13, 11, 9).unwrap();
    for transport in [Transport::Absorbing, Transport::Seed] {
        for method in [Method::TimeStepping, Method::Sweep] {
            let settings = BakeSettings {
                size: 13,
                ground_albedo: Some(vec![0.25; 3]),
                solver: SolverSettings {
                    method,
                    transport,
                    ..SolverSettings::default()
                },
                ..BakeSettings::default()
            };
            let mut solver: Box<dyn SteadySolver> = match method {
                Method::TimeStepping => Box::new(TimeStepping::new(common::opencl())),
                Method::Sweep => Box::new(TransportSweep::new(common::opencl())),
            };
            let b = bake(&BakeInput::empty(dims), &settings, solver.as_mut(), |_| {}).unwrap();
            for (j, want) in [(0usize, 5.0f32), (6, 0.0), (12, 0.0), (3, 0.0)] {
                let f = b.field(j, 1).unwrap();
                for y in 0..dims.ny {
                    for x in 0..dims.nx {
                        let got = f[dims.index(x, y, 0)];
                        assert!(
                            (got - want).abs() < 1e-4,
                            "{transport:?}, {method:?}: B_{j} at ({x}, {y}, 0) received {got}, exact {want}"
                        );
                    }
                }
            }
        }
    }
}
