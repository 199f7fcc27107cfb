#![allow(clippy::needless_range_loop)]
//! Basis selection: the O(1) closed form against a brute-force intersection with all 32 faces.

mod common;

use common::Rng;
use forestcl::lattice::basis::{select, select_brute_force, FACES};
use forestcl::lattice::d3q19::unit;

fn check(d: [f64; 3]) {
    let a = select(d).unwrap();
    let b = select_brute_force(d, 1e-12).unwrap_or_else(|| panic!("no face for {d:?}"));
    assert!(
        a.weights.iter().all(|w| w.is_finite() && *w >= 0.0),
        "{d:?}: {a:?}"
    );
    assert!((a.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    // Same blend: compare weight per direction index (faces may differ on shared edges only
    // where the differing vertex has weight zero).
    for (k, &i) in a.indices.iter().enumerate() {
        let wb = b
            .indices
            .iter()
            .position(|&x| x == i)
            .map(|p| b.weights[p])
            .unwrap_or(0.0);
        assert!((a.weights[k] - wb).abs() < 1e-9, "{d:?}: {a:?} vs {b:?}");
    }
    // The blend of the face's unit vectors points along d.
    let mut v = [0.0; 3];
    for k in 0..3 {
        let u = unit(a.indices[k]);
        for c in 0..3 {
            v[c] += a.weights[k] * u[c];
        }
    }
    let (n, m) = (
        v.iter().map(|x| x * x).sum::<f64>().sqrt(),
        d.iter().map(|x| x * x).sum::<f64>().sqrt(),
    );
    let cos = (0..3).map(|c| v[c] * d[c]).sum::<f64>() / (n * m);
    assert!(cos > 1.0 - 1e-12, "{d:?}: blend direction off by cos {cos}");
}

#[test]
fn closed_form_matches_brute_force_on_random_directions() {
    let mut rng = Rng(2024);
    for _ in 0..20_000 {
        let d = [
            rng.uniform() * 2.0 - 1.0,
            rng.uniform() * 2.0 - 1.0,
            rng.uniform() * 2.0 - 1.0,
        ];
        if d.iter().map(|x| x * x).sum::<f64>() > 1e-6 {
            check(d);
        }
    }
}

#[test]
fn vertices_edges_and_face_centres() {
    for i in 1..19 {
        let b = select(unit(i)).unwrap();
        let k = b
            .indices
            .iter()
            .position(|&x| x == i)
            .expect("vertex direction selects itself");
        assert!((b.weights[k] - 1.0).abs() < 1e-12);
        check(unit(i));
    }
    for f in FACES {
        let (p, q) = (unit(f[0]), unit(f[1]));
        check([
            (p[0] + q[0]) / 2.0,
            (p[1] + q[1]) / 2.0,
            (p[2] + q[2]) / 2.0,
        ]); // a hull edge
        let r = unit(f[2]);
        let c = [
            (p[0] + q[0] + r[0]) / 3.0,
            (p[1] + q[1] + r[1]) / 3.0,
            (p[2] + q[2] + r[2]) / 3.0,
        ];
        let b = select(c).unwrap();
        let mut got = b.indices;
        got.sort_unstable();
        assert_eq!(got, f, "face centre selects its own face");
    }
    check([1.0, 1.0, 1.0]);
    check([-2.0, 1.0, 1.0]);
}
