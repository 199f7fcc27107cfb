#![allow(clippy::needless_range_loop)]
//! The solver against exact answers (docs/lighting-model.md), on PoCL.

mod common;

use common::{field, omega, random_problem, Rng};
use forestcl::lattice::d3q19::Q;
use forestcl::lattice::grid::{point_source, uniform, Boundary, Dims};
use forestcl::lattice::oblique::edge_density;
use forestcl::lattice::omega::Transport;
use forestcl::solve::opencl::ClStepper;
use forestcl::solve::uncollided::uncollided;
use forestcl::solve::{Problem, Stepper};

fn msd(rho: &[f32], d: Dims) -> f64 {
    let c = [(d.nx / 2) as f64, (d.ny / 2) as f64, (d.nz / 2) as f64];
    let (mut m, mut w) = (0.0, 0.0);
    for (k, &v) in rho.iter().enumerate() {
        let [x, y, z] = d.coords(k);
        let r2 = (x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2) + (z as f64 - c[2]).powi(2);
        m += v as f64 * r2;
        w += v as f64;
    }
    m / w
}

/// Eq. (6): with g = 0, the seed variant and nu = 1, a point source spreads with
/// D = (2/sigma_t - 1) / (4 (1 + sigma_a)). Exact MSDs after 100 steps on 129^3 (docs/lighting-model.md).
#[test]
fn diffusion_limit_matches_eq6() {
    let d = Dims::cube(129).unwrap();
    for (s, a, exact_msd) in [
        (1.0, 0.0, 150.000),
        (0.5, 0.0, 444.000),
        (0.7, 0.3, 115.305),
        (0.5, 0.5, 99.833),
    ] {
        let p = Problem::new(
            d,
            vec![1.0; d.nodes()],
            omega(s, a, 0.0, Transport::Seed),
            Boundary::Periodic,
            point_source(d),
        );
        let mut st = ClStepper::new(&common::runtime(), &p).unwrap();
        st.step(60).unwrap();
        let m60 = msd(&st.density(0).unwrap(), d);
        st.step(40).unwrap();
        let m100 = msd(&st.density(0).unwrap(), d);
        let measured = (m100 - m60) / (6.0 * 40.0);
        let formula = (2.0 / (s + a) - 1.0) / (4.0 * (1.0 + a));
        assert!(
            (measured / formula - 1.0).abs() < 0.01,
            "({s}, {a}): D = {measured:.5}, eq. 6 gives {formula:.5}"
        );
        assert!(
            (m100 / exact_msd - 1.0).abs() < 1e-4,
            "({s}, {a}): MSD(100) = {m100:.4}, exact {exact_msd}"
        );
    }
}

/// The true-sink variant spreads with D = (2 - sigma_a - sigma_t) / (4 sigma_s) (docs/lighting-model.md).
#[test]
fn absorbing_variant_diffusion_constant() {
    let d = Dims::cube(97).unwrap();
    let (s, a) = (0.6, 0.1);
    let p = Problem::new(
        d,
        vec![1.0; d.nodes()],
        omega(s, a, 0.0, Transport::Absorbing),
        Boundary::Periodic,
        point_source(d),
    );
    let mut st = ClStepper::new(&common::runtime(), &p).unwrap();
    st.step(40).unwrap();
    let m40 = msd(&st.density(1).unwrap(), d);
    st.step(30).unwrap();
    let m70 = msd(&st.density(1).unwrap(), d);
    let measured = (m70 - m40) / (6.0 * 30.0);
    let formula = (2.0 - a - (s + a)) / (4.0 * s);
    assert!(
        (measured / formula - 1.0).abs() < 0.01,
        "D = {measured:.5}, formula {formula:.5}"
    );
}

#[test]
fn seed_variant_conserves_mass_on_a_periodic_lattice() {
    let d = Dims::new(20, 17, 15).unwrap();
    let p = random_problem(
        d,
        omega(0.45, 0.4, 0.5, Transport::Seed),
        Boundary::Periodic,
        3,
    );
    let total = |f: &[f32]| f.iter().map(|&v| v as f64).sum::<f64>();
    let m0 = total(&p.initial());
    let mut st = ClStepper::new(&common::runtime(), &p).unwrap();
    st.step(50).unwrap();
    let m = total(&st.state().unwrap());
    assert!((m / m0 - 1.0).abs() < 1e-5, "mass {m0} -> {m}");
}

#[test]
fn absorbing_variant_decays_at_the_predicted_rate() {
    let d = Dims::cube(16).unwrap();
    let (nu, s, a) = (0.7f32, 0.4, 0.3);
    let mut rng = Rng(11);
    let f = field(&mut rng, Q * d.nodes(), 0.0, 1.0);
    let p = Problem::new(
        d,
        vec![nu; d.nodes()],
        omega(s, a, 0.3, Transport::Absorbing),
        Boundary::Periodic,
        f,
    );
    // Moving photons of direction j decay by 1 - nu_j sigma_a per step (nu_j: the node's
    // density for j's step, lattice/oblique.rs), and scattering moves them between the axial
    // and the edge class at rates Omega fixes by symmetry. So the class totals (A, E) follow
    // an exact 2 x 2 recursion.
    let n = d.nodes();
    let class = |f: &[f32]| {
        let sum = |r: std::ops::Range<usize>| {
            f[r.start * n..r.end * n]
                .iter()
                .map(|&v| v as f64)
                .sum::<f64>()
        };
        (sum(1..7), sum(7..Q))
    };
    let m = &p.omega.m;
    let into = |rows: std::ops::Range<usize>, j: usize| rows.map(|i| m[i][j]).sum::<f64>();
    let (na, ne) = (nu as f64, edge_density(nu) as f64);
    let (mut ca, mut ce) = class(&p.initial());
    for _ in 0..20 {
        (ca, ce) = (
            ca * (1.0 + na * into(1..7, 1)) + ce * ne * into(1..7, 7),
            ce * (1.0 + ne * into(7..Q, 7)) + ca * na * into(7..Q, 1),
        );
    }
    let mut st = ClStepper::new(&common::runtime(), &p).unwrap();
    st.step(20).unwrap();
    let (ga, ge) = class(&st.state().unwrap());
    let (m0, want) = (class(&p.initial()), ca + ce);
    let got = ga + ge;
    assert!(
        (got / want - 1.0).abs() < 1e-4,
        "moving photons {got:.6e} after 20 steps, exact {want:.6e} (from {:.6e})",
        m0.0 + m0.1
    );
    // Every class loses at least its own absorption.
    assert!(got < (m0.0 + m0.1) * (1.0 - na * a).powi(20));
}

#[test]
fn zero_density_passes_every_beam_unchanged() {
    let d = Dims::new(12, 10, 9).unwrap();
    for j in 1..Q {
        let p = Problem::new(
            d,
            vec![0.0; d.nodes()],
            omega(0.6, 0.4, 0.8, Transport::Absorbing),
            Boundary::base(j),
            vec![0.0; Q * d.nodes()],
        );
        let mut st = ClStepper::new(&common::runtime(), &p).unwrap();
        st.step(12).unwrap();
        let f = st.state().unwrap();
        let n = d.nodes();
        for i in 0..Q {
            let want = if i == j { 1.0 } else { 0.0 };
            assert!(
                f[i * n..(i + 1) * n].iter().all(|&v| v == want),
                "beam {j}: direction {i} is not {want}"
            );
        }
    }
}

#[test]
fn empty_lattice_under_uniform_sky_is_uniform() {
    let d = Dims::cube(10).unwrap();
    let p = Problem::new(
        d,
        vec![0.0; d.nodes()],
        omega(0.5, 0.5, 0.0, Transport::Seed),
        Boundary::base(0),
        vec![0.0; Q * d.nodes()],
    );
    let mut st = ClStepper::new(&common::runtime(), &p).unwrap();
    st.step(10).unwrap();
    let rho = st.density(1).unwrap();
    assert!(
        rho.iter().all(|&v| v == 18.0),
        "moving density is not 18 everywhere"
    );
}

/// With no scattering, the absorbing variant's steady state is exactly the uncollided march:
/// Beer-Lambert through a slab, for an axial and an oblique beam (an oblique step is sqrt 2
/// long and meets the matter of 1 - (1 - nu)^sqrt 2: docs/lighting-model.md, defect 3).
#[test]
fn beer_lambert_through_a_slab_matches_the_march() {
    let d = Dims::cube(16).unwrap();
    let mut nu = vec![0.0f32; d.nodes()];
    for z in 6..9 {
        for y in 0..16 {
            for x in 0..16 {
                nu[d.index(x, y, z)] = 0.5;
            }
        }
    }
    for j in [6, 18] {
        let p = Problem::new(
            d,
            nu.clone(),
            omega(0.0, 0.8, 0.0, Transport::Absorbing),
            Boundary::base(j),
            vec![0.0; Q * d.nodes()],
        );
        let mut st = ClStepper::new(&common::runtime(), &p).unwrap();
        st.step(40).unwrap();
        let f = st.state().unwrap();
        let u = uncollided(d, &nu, 0.8, j);
        let n = d.nodes();
        let err = f[j * n..(j + 1) * n]
            .iter()
            .zip(&u)
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        assert!(err < 1e-6, "beam {j}: LB and march differ by {err}");
        // Below the slab (z < 6) the beam has crossed 3 nodes of nu = 0.5, sigma_a = 0.8;
        // the oblique one meets 1 - 0.5^sqrt 2 of each node, as far as a sqrt 2 longer path.
        let nu_j = if j == 6 {
            0.5
        } else {
            1.0 - 0.5f64.powf(std::f64::consts::SQRT_2)
        };
        let want = (1.0 - nu_j * 0.8).powi(3) as f32;
        assert!(
            (u[d.index(8, 8, 3)] - want).abs() < 1e-6,
            "beam {j}: {} vs {want}",
            u[d.index(8, 8, 3)]
        );
    }
}

/// The problem is linear in the boundary values: a blend of base solutions is the solution for
/// the blended boundary (what relighting relies on).
#[test]
fn blended_base_solutions_equal_the_blended_boundary() {
    let d = Dims::new(14, 12, 10).unwrap();
    let mut rng = Rng(5);
    let nu = field(&mut rng, d.nodes(), 0.0, 1.0);
    let o = omega(0.5, 0.4, 0.5, Transport::Absorbing);
    let (idx, w) = ([5usize, 11, 15], [0.2f32, 0.5, 0.3]);
    let solve = |bc: Boundary| {
        let p = Problem::new(d, nu.clone(), o.clone(), bc, vec![0.0; Q * d.nodes()]);
        let mut st = ClStepper::new(&common::runtime(), &p).unwrap();
        st.step(30).unwrap();
        st.density(1).unwrap()
    };
    let mut bc = [0.0f32; Q];
    for k in 0..3 {
        bc[idx[k]] = w[k];
    }
    let blended = solve(Boundary::Fixed(bc));
    let parts: Vec<Vec<f32>> = idx.iter().map(|&j| solve(Boundary::base(j))).collect();
    for n in 0..d.nodes() {
        let sum: f32 = (0..3).map(|k| w[k] * parts[k][n]).sum();
        assert!(
            (sum - blended[n]).abs() < 1e-5,
            "node {n}: {sum} vs {}",
            blended[n]
        );
    }
}

#[test]
fn uniform_field_helper_fills_every_direction() {
    let d = Dims::cube(4).unwrap();
    let f = uniform(d, &[2.0; Q]);
    assert!(f.iter().all(|&v| v == 2.0));
}
