//! The transport sweep (solve/sweep) against time stepping's fixed point, and its kernels
//! against the plain-Rust sweep.

mod common;

use common::{omega, rel_max_diff};
use forestcl::bake::{bake, BakeInput};
use forestcl::config::{BakeSettings, Method, SolverSettings};
use forestcl::lattice::d3q19::Q;
use forestcl::lattice::grid::{Boundary, Dims};
use forestcl::lattice::omega::{Medium, Omega, Transport};
use forestcl::solve::steady::{Backend, SteadySolver};
use forestcl::solve::sweep::opencl::{ClSweeper, LineKernels};
use forestcl::solve::sweep::{new_sweeper, run_sweeps, Sweeper, TransportSweep};
use forestcl::solve::uncollided::uncollided_start;
use forestcl::solve::Problem;
use forestcl::solve::TimeStepping;

/// Agreement of the two solvers' fixed points (relative, max norm over the lattice).
const FIXED_POINT_TOL: f64 = 1e-5;

fn tight() -> SolverSettings {
    SolverSettings {
        tolerance: 1e-10,
        max_steps: 20_000,
        sweep_tolerance: 1e-7,
        max_passes: 4_000,
        ..SolverSettings::default()
    }
}

/// A crown-like density: a ball of random matter with empty nodes, inside empty space.
fn ball(d: Dims, peak: f32, seed: u64) -> Vec<f32> {
    let mut rng = common::Rng(seed);
    let c = [d.nx, d.ny, d.nz].map(|n| (n as f64 - 1.0) / 2.0);
    (0..d.nodes())
        .map(|k| {
            let p = d.coords(k);
            let r2: f64 = (0..3).map(|a| ((p[a] as f64 - c[a]) / c[a]).powi(2)).sum();
            if r2 < 0.6 && rng.uniform() > 0.15 {
                peak * rng.uniform() as f32
            } else {
                0.0
            }
        })
        .collect()
}

fn problem(d: Dims, nu: Vec<f32>, omega: Omega, boundary: Boundary) -> Problem {
    let start = uncollided_start(d, &nu, omega.medium.sigma_t(), &boundary);
    Problem::new(d, nu, omega, boundary, start)
}

/// Both solvers on OpenCL, tightly converged, and the plain-Rust sweep in f64: the kernel
/// sweep is the f64 fixed point to f32 rounding, and time stepping's fixed point agrees.
fn agree(p: &Problem, transport: Transport, what: &str) {
    let s = SolverSettings {
        transport,
        ..tight()
    };
    let ts = TimeStepping::new(common::opencl())
        .solve(p, &s, None)
        .unwrap();
    let sw = TransportSweep::new(common::opencl())
        .solve(p, &s, None)
        .unwrap();
    let exact = TransportSweep::new(Backend::Reference)
        .solve(p, &s, None)
        .unwrap();
    assert!(
        sw.density.iter().all(|v| v.is_finite() && *v >= 0.0),
        "{what}: bad density"
    );
    // Time stepping reports a ground layer's nodes as held; they are not (the ground reflects
    // there) and bakes never sample them, so the layer is left out of the comparison.
    let skip = match p.boundary.ground() {
        Some(_) => p.dims.nx * p.dims.ny,
        None => 0,
    };
    let e = rel_max_diff(&sw.density[skip..], &ts.density[skip..]);
    let k = rel_max_diff(&sw.density, &exact.density);
    let t = rel_max_diff(&ts.density[skip..], &exact.density[skip..]);
    eprintln!(
        "{what}: {} steps / {} passes (converged {}, estimate {:.1e}); sweep-ts {e:.2e}, sweep-f64 {k:.2e}, ts-f64 {t:.2e}",
        ts.steps, sw.steps, sw.converged, sw.residual
    );
    assert!(k < 2e-6, "{what}: kernel sweep vs f64 sweep {k:.2e}");
    match transport {
        Transport::Absorbing => {
            assert!(
                e < FIXED_POINT_TOL,
                "{what}: sweep vs time stepping {e:.2e}"
            )
        }
        // Under `seed` every absorbed photon is re-emitted, so time stepping converges slowly
        // and its f32 state stalls about 1.5e-5 short of the f64 fixed point the sweep holds
        // to 2e-7: measured against that, not against each other.
        Transport::Seed => assert!(t < 3e-5, "{what}: time stepping vs f64 sweep {t:.2e}"),
    }
}

#[test]
fn sweep_reaches_the_time_stepping_fixed_point_on_crowns_and_media() {
    let d = Dims::new(18, 16, 20).unwrap();
    let cases: &[(f64, f64, f64, Transport)] = &[
        (0.3, 0.7, 0.45, Transport::Absorbing), // leaf-like
        (0.9, 0.1, 0.0, Transport::Absorbing),  // highly scattering
        (0.5, 0.5, 1.0, Transport::Absorbing),  // all forward
        (0.5, 0.5, -1.0, Transport::Absorbing), // all backward
        (0.3, 0.3, -0.5, Transport::Seed),      // literal model (re-emits what it absorbs)
    ];
    for (k, &(s, a, g, t)) in cases.iter().enumerate() {
        let o = Omega::new(Medium::new(s, a, g).unwrap(), t, 1.0).unwrap();
        for bc in [Boundary::base(0), Boundary::base(6), Boundary::base(13)] {
            let p = problem(d, ball(d, 0.9, k as u64), o.clone(), bc);
            agree(&p, t, &format!("s={s} a={a} g={g} {t:?} {bc:?}"));
        }
    }
}

#[test]
fn sweep_reaches_the_fixed_point_over_a_ground_and_with_wood() {
    let d = Dims::cube(17).unwrap();
    let leaf = omega(0.3, 0.6, 0.45, Transport::Absorbing);
    let bark = omega(0.1, 0.9, 0.0, Transport::Absorbing);
    for j in [0, 5, 9, 16] {
        let bc = Boundary::base_over_ground(j, 0.3);
        let p = problem(d, ball(d, 0.8, j as u64), leaf.clone(), bc);
        agree(&p, Transport::Absorbing, &format!("ground, B_{j}"));
        let share = ball(d, 1.0, 40 + j as u64);
        let p = problem(d, ball(d, 0.8, j as u64), leaf.clone(), Boundary::base(j))
            .with_mixture(share, bark.clone())
            .unwrap();
        agree(&p, Transport::Absorbing, &format!("leaf and wood, B_{j}"));
    }
}

#[test]
fn sweep_handles_the_positivity_limit_and_full_density() {
    // nu sigma_t = 1 at the positivity limit: a node absorbs all it meets.
    let d = Dims::cube(14).unwrap();
    for (s, a) in [(0.0, 1.0), (0.9, 0.1), (0.5, 0.5)] {
        let o = Omega::new(Medium::new(s, a, 0.0).unwrap(), Transport::Absorbing, 1.0).unwrap();
        for nu in [1.0f32, 0.999] {
            let p = problem(d, vec![nu; d.nodes()], o.clone(), Boundary::base(0));
            agree(
                &p,
                Transport::Absorbing,
                &format!("uniform nu={nu} s={s} a={a}"),
            );
        }
    }
    // Empty space: the start state (the beams) is already the answer; one pass confirms it.
    let o = omega(0.3, 0.7, 0.0, Transport::Absorbing);
    let p = problem(d, vec![0.0; d.nodes()], o, Boundary::base(7));
    let mut sw = new_sweeper(&common::opencl(), &p).unwrap();
    let (st, _) = run_sweeps(sw.as_mut(), &p, &tight(), None, None).unwrap();
    assert!(
        st.converged && st.steps <= 2 && st.residual == 0.0,
        "{st:?}"
    );
}

#[test]
fn sweep_kernels_match_the_plain_rust_sweep() {
    // A fixed number of passes on both back-ends (the tolerance cannot stop them early).
    let d = Dims::new(21, 13, 11).unwrap();
    let fixed = SolverSettings {
        sweep_tolerance: 1e-30,
        max_passes: 3,
        ..SolverSettings::default()
    };
    let leaf = omega(0.35, 0.55, 0.6, Transport::Absorbing);
    let bark = omega(0.1, 0.9, 0.0, Transport::Absorbing);
    let seed = omega(0.4, 0.5, -0.3, Transport::Seed);
    let cases = [
        (
            "leaf, B_0",
            problem(d, ball(d, 0.9, 1), leaf.clone(), Boundary::base(0)),
        ),
        (
            "seed, B_11",
            problem(d, ball(d, 0.9, 2), seed, Boundary::base(11)),
        ),
        (
            "ground, B_6",
            problem(
                d,
                ball(d, 0.9, 3),
                leaf.clone(),
                Boundary::base_over_ground(6, 0.4),
            ),
        ),
        (
            "wood, B_17",
            problem(d, ball(d, 0.9, 4), leaf, Boundary::base(17))
                .with_mixture(ball(d, 1.0, 5), bark)
                .unwrap(),
        ),
    ];
    // Taller lattices tile the planes by up to four line ids a work-item (a 2-core device;
    // many cores tile finer); plane ids reach past one tile along both march axes.
    let tall = Dims::new(21, 40, 37).unwrap();
    let cases = cases.into_iter().chain([
        (
            "tall, ground, B_15",
            problem(
                tall,
                ball(tall, 0.9, 6),
                omega(0.35, 0.55, 0.6, Transport::Absorbing),
                Boundary::base_over_ground(15, 0.3),
            ),
        ),
        (
            "tall, B_4",
            problem(
                tall,
                ball(tall, 0.9, 7),
                omega(0.35, 0.55, 0.6, Transport::Absorbing),
                Boundary::base(4),
            ),
        ),
    ]);
    for (what, p) in cases {
        let d = p.dims;
        let mut reference = new_sweeper(&Backend::Reference, &p).unwrap();
        let (st, _) = run_sweeps(reference.as_mut(), &p, &fixed, None, None).unwrap();
        assert_eq!(st.steps, 3);
        let want = reference.state().unwrap();
        // Both line kernels (lines for GPUs, planes for CPUs) on whatever device runs this.
        for kernels in [LineKernels::Lines, LineKernels::Planes] {
            let mut sw = ClSweeper::with_kernels(&common::runtime(), &p, kernels).unwrap();
            let (st, _) = run_sweeps(&mut sw, &p, &fixed, None, None).unwrap();
            assert_eq!(st.steps, 3);
            let got = sw.state().unwrap();
            assert_eq!(got.len(), Q * d.nodes());
            // Moving directions (f_0 is stored only under `seed` and follows the sources).
            let e = rel_max_diff(&got[d.nodes()..], &want[d.nodes()..]);
            eprintln!("{what}, {kernels:?}: kernel vs reference {e:.2e}");
            assert!(e < 2e-6, "{what}, {kernels:?}: kernel vs reference {e:.2e}");
        }
    }
}

#[test]
fn a_periodic_lattice_is_refused_by_the_sweep() {
    let d = Dims::cube(8).unwrap();
    let o = omega(0.3, 0.7, 0.0, Transport::Absorbing);
    let p = Problem::new(
        d,
        vec![0.5; d.nodes()],
        o,
        Boundary::Periodic,
        vec![0.0; Q * d.nodes()],
    );
    let e = new_sweeper(&common::opencl(), &p)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("fixed boundary"), "{e}");
}

/// The built-in crown baked both ways: every stored field agrees.
#[test]
fn crown_bakes_agree_between_the_solvers() {
    let input = BakeInput::crown(24);
    let mut runs = Vec::new();
    for method in [Method::TimeStepping, Method::Sweep] {
        let mut s = BakeSettings {
            size: 24,
            ..BakeSettings::default()
        };
        s.solver = SolverSettings { method, ..tight() };
        let mut solver = forestcl::solve::ConfiguredSolver::new(common::opencl());
        runs.push(bake(&input, &s, &mut solver, |_| {}).unwrap());
    }
    let (a, b) = (&runs[0], &runs[1]);
    assert_eq!(a.payload.len(), b.payload.len());
    let e = rel_max_diff(&b.payload, &a.payload);
    let passes: usize = b.header.stats.iter().map(|s| s.steps).sum();
    let steps: usize = a.header.stats.iter().map(|s| s.steps).sum();
    eprintln!("crown 24: {steps} steps, {passes} passes, difference {e:.2e}");
    assert!(e < FIXED_POINT_TOL, "crown bakes differ by {e:.2e}");
    // Converged, or stalled at f32 rounding short of the (tight) tolerance: never the cap.
    assert!(b.header.stats.iter().all(|s| s.steps < tight().max_passes));
    // With the default settings the sweep needs several times fewer passes than steps.
    let count = |method| {
        let mut s = BakeSettings {
            size: 24,
            ..BakeSettings::default()
        };
        s.solver.method = method;
        let mut solver = forestcl::solve::ConfiguredSolver::new(common::opencl());
        let b = bake(&input, &s, &mut solver, |_| {}).unwrap();
        b.header.stats.iter().map(|s| s.steps).sum::<usize>()
    };
    let (steps, passes) = (count(Method::TimeStepping), count(Method::Sweep));
    eprintln!("crown 24, default settings: {steps} steps, {passes} passes");
    assert!(passes * 4 < steps, "{passes} passes against {steps} steps");
}

/// The same on a real OBJ plant with bark (../shared; skipped where absent).
#[test]
fn obj_plant_bakes_agree_between_the_solvers() {
    let obj = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/plants/sapling_aspen/sapling_quaking_aspen.obj");
    if !obj.exists() {
        eprintln!("skipping: {} is absent", obj.display());
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "[bake]\nsize = 28\n[[model]]\nname = \"aspen\"\nobj = {:?}\nup = \"z\"\n[[instance]]\nmodel = \"aspen\"\n",
        obj.to_str().unwrap()
    );
    let path = dir.path().join("t.toml");
    let scene = forestcl::scene::Scene::from_config(
        forestcl::config::Config::parse(&text, &path).unwrap(),
        "t",
        dir.path(),
    )
    .unwrap();
    let m = &scene.models[0];
    let input = forestcl::pipeline::plain::model_input(m).unwrap();
    assert!(input.wood_share.is_some(), "the aspen has bark");
    let mut fields = Vec::new();
    for method in [Method::TimeStepping, Method::Sweep] {
        let mut s = m.bake.clone();
        s.solver = SolverSettings { method, ..tight() };
        let mut solver = forestcl::solve::ConfiguredSolver::new(common::opencl());
        fields.push(bake(&input, &s, &mut solver, |_| {}).unwrap().payload);
    }
    let e = rel_max_diff(&fields[1], &fields[0]);
    eprintln!("aspen 28: difference {e:.2e}");
    assert!(e < FIXED_POINT_TOL, "aspen bakes differ by {e:.2e}");
}

#[test]
fn the_device_marches_the_uncollided_start_the_host_builds() {
    // A lattice whose x extent is not a whole number of lanes; beams along every kind of
    // direction (+-x rows, planes along y and z, edges), over a ground and not, and B_0's
    // eighteen at once. The host builds the start in f64, the device in f32.
    let d = Dims::new(21, 13, 11).unwrap();
    let leaf = omega(0.35, 0.55, 0.6, Transport::Absorbing);
    for (k, j) in [0, 1, 2, 3, 6, 8, 11, 14, 15, 18].into_iter().enumerate() {
        for ground in [false, true] {
            let boundary = match ground {
                true => Boundary::base_over_ground(j, 0.4),
                false => Boundary::base(j),
            };
            let nu = ball(d, 0.9, 10 + k as u64);
            let keep = (j > 0).then_some(j);
            let sigma_t = leaf.medium.sigma_t();
            let p = Problem::from_beams(d, nu, leaf.clone(), boundary, sigma_t, keep).unwrap();
            let want = p.initial().into_owned();
            assert!(
                want[d.nodes()..].iter().any(|&v| v > 0.0 && v < 0.5),
                "B_{j}: no shade"
            );
            for kernels in [LineKernels::Lines, LineKernels::Planes] {
                let mut sw = ClSweeper::with_kernels(&common::runtime(), &p, kernels).unwrap();
                let got = sw.state().unwrap();
                let e = rel_max_diff(&got, &want);
                assert!(e < 1e-6, "B_{j}, ground {ground}, {kernels:?}: {e:.2e}");
                let n = d.nodes();
                let kept = sw.kept_start();
                assert_eq!(kept.as_deref(), keep.map(|j| &got[j * n..(j + 1) * n]));
            }
        }
    }
}

#[test]
fn the_device_flux_vector_is_the_states_own() {
    // lb_flux against stepper::flux_of on the state it reads, after some passes: a lattice
    // whose x extent is not a whole number of lanes, over a ground, B_0 and an edge beam.
    let d = Dims::new(21, 13, 11).unwrap();
    let leaf = omega(0.35, 0.55, 0.6, Transport::Absorbing);
    for j in [0usize, 12] {
        let nu = ball(d, 0.9, 40 + j as u64);
        let p = Problem::from_beams(
            d,
            nu,
            leaf.clone(),
            Boundary::base_over_ground(j, 0.4),
            1.0,
            None,
        )
        .unwrap();
        let mut sw = ClSweeper::new(&common::runtime(), &p).unwrap();
        for _ in 0..5 {
            sw.pass().unwrap();
        }
        let f = sw.state().unwrap();
        let want = forestcl::solve::stepper::flux_of(&f, d.nodes());
        let got = sw.flux().unwrap();
        let e = rel_max_diff(&got, &want);
        assert!(
            e < 1e-6 && want.iter().any(|&v| v.abs() > 0.1),
            "B_{j}: {e:.2e}"
        );
    }
}
