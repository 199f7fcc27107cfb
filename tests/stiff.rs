//! Stiff and extreme parameters: no NaN, no Inf, no negative density, and a steady state is
//! reached or the step cap is reported.

mod common;

use forestcl::config::SolverSettings;
use forestcl::lattice::d3q19::Q;
use forestcl::lattice::grid::{Boundary, Dims};
use forestcl::lattice::omega::{Medium, Omega, Transport};
use forestcl::solve::steady::{new_stepper, run_to_steady};
use forestcl::solve::Problem;

#[test]
fn extreme_parameters_stay_finite_and_non_negative() {
    let d = Dims::cube(14).unwrap();
    let media = [
        (0.0, 0.0),
        (0.0, 1.0),
        (1.0, 0.0),
        (0.5, 0.5),
        (0.999, 0.001),
    ];
    let mut cases = 0;
    for g in [-1.0, -0.999, 0.0, 0.999, 1.0] {
        for (s, a) in media {
            for nu in [0.0f32, 1.0] {
                for transport in [Transport::Seed, Transport::Absorbing] {
                    let omega =
                        Omega::new(Medium::new(s, a, g).unwrap(), transport, nu as f64).unwrap();
                    for bc in [Boundary::base(0), Boundary::base(5), Boundary::base(14)] {
                        let p = Problem::new(
                            d,
                            vec![nu; d.nodes()],
                            omega.clone(),
                            bc,
                            vec![0.0; Q * d.nodes()],
                        );
                        let settings = SolverSettings {
                            transport,
                            ..SolverSettings::default()
                        };
                        let mut st = new_stepper(&common::opencl(), &p).unwrap();
                        let (state, _) =
                            run_to_steady(st.as_mut(), &p, &settings, None, None).unwrap();
                        let what =
                            format!("g={g} sigma_s={s} sigma_a={a} nu={nu} {transport:?} {bc:?}");
                        assert!(
                            state.density.iter().all(|v| v.is_finite() && *v >= 0.0),
                            "{what}: bad density"
                        );
                        assert!(
                            state.residual.is_finite(),
                            "{what}: residual {}",
                            state.residual
                        );
                        assert!(
                            state.converged || state.steps == settings.step_cap(d),
                            "{what}: stopped early without converging"
                        );
                        let f = st.state().unwrap();
                        assert!(
                            f.iter().all(|v| v.is_finite() && *v >= 0.0),
                            "{what}: bad f"
                        );
                        cases += 1;
                    }
                }
            }
        }
    }
    assert_eq!(cases, 5 * 5 * 2 * 2 * 3);
}

#[test]
fn step_cap_is_reported_as_not_converged() {
    let d = Dims::cube(24).unwrap();
    let omega = Omega::new(Medium::new(1.0, 0.0, 0.0).unwrap(), Transport::Seed, 1.0).unwrap();
    let p = Problem::new(
        d,
        vec![1.0; d.nodes()],
        omega,
        Boundary::base(0),
        vec![0.0; Q * d.nodes()],
    );
    let settings = SolverSettings {
        tolerance: 1e-9,
        max_steps: 10,
        ..SolverSettings::default()
    };
    let mut st = new_stepper(&common::opencl(), &p).unwrap();
    let (state, _) = run_to_steady(st.as_mut(), &p, &settings, None, None).unwrap();
    assert!(!state.converged);
    assert_eq!(state.steps, 10);
}

#[test]
fn unstable_parameters_are_rejected_with_the_value_and_limit() {
    let e = Omega::new(Medium::new(0.9, 0.9, 0.5).unwrap(), Transport::Seed, 1.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("exceeds the limit 1") && e.contains("sigma_s = 0.9"),
        "{e}"
    );
    assert!(Medium::new(-0.1, 0.0, 0.0).is_err());
    assert!(Medium::new(0.1, 0.0, 1.01).is_err());
    assert!(Medium::new(f64::NAN, 0.0, 0.0).is_err());
}

#[test]
fn every_extreme_case_is_finite_or_refused_with_its_reason() {
    use forestcl::report::stability::{cases, run_case, Outcome};
    let all = cases(16);
    assert!(all.len() > 20);
    for c in &all {
        let o = run_case(&common::runtime(), c);
        eprintln!("{}: {o:?}", c.what);
        match o {
            Outcome::Finite { .. } => {}
            Outcome::Refused(m) => assert!(!m.is_empty(), "{}", c.what),
            Outcome::Broken(m) => panic!("{}: {m}", c.what),
        }
    }
    // The ones that must be refused are, with a message naming the value.
    for (what, needle) in [
        ("sigma_t past it", "1.2"),
        ("negative sigma_s", "sigma"),
        ("|g| > 1", "g"),
        ("nu > 1", "nu"),
        ("2^3 lattice", "lattice size"),
        ("2048^3", "lattice size"),
    ] {
        let c = all.iter().find(|c| c.what.starts_with(what)).unwrap();
        match run_case(&common::runtime(), c) {
            Outcome::Refused(m) => assert!(m.to_lowercase().contains(needle), "{what}: {m}"),
            o => panic!("{what} should be refused: {o:?}"),
        }
    }
}

#[test]
fn the_sun_at_the_zenith_horizon_and_below_and_degenerate_models_render_finite_or_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let rows = forestcl::report::stability::scene_cases(&common::runtime(), dir.path());
    assert_eq!(rows.len(), 6);
    for (what, o) in &rows {
        eprintln!("{what}: {o}");
        assert!(
            o.starts_with("finite") || o.starts_with("refused"),
            "{what}: {o}"
        );
        if what.starts_with("sun") || what.contains("single triangle") {
            assert!(o.starts_with("finite"), "{what}: {o}");
        }
    }
}
