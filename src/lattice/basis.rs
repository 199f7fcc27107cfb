//! Basis selection on the 32-face polyhedron over the 18 normalised lattice directions
//! (section 3.1): a direction is written as a convex blend of the three base solutions whose
//! directions span the hull face it passes through.
//!
//! Convention: `dir` is the direction photons *travel* (from the sun into the scene), in the
//! model's lattice frame, the same sense as `C[j]` for base solution `B_j`.

use super::d3q19::{index_of, unit};
use crate::error::{Error, Result};

/// The 32 hull faces (a cuboctahedron whose squares are capped by axial pyramids).
pub const FACES: [[usize; 3]; 32] = [
    [1, 7, 11],
    [1, 7, 12],
    [1, 8, 11],
    [1, 8, 12],
    [2, 9, 13],
    [2, 9, 14],
    [2, 10, 13],
    [2, 10, 14],
    [3, 7, 15],
    [3, 7, 16],
    [3, 9, 15],
    [3, 9, 16],
    [4, 8, 17],
    [4, 8, 18],
    [4, 10, 17],
    [4, 10, 18],
    [5, 11, 15],
    [5, 11, 17],
    [5, 13, 15],
    [5, 13, 17],
    [6, 12, 16],
    [6, 12, 18],
    [6, 14, 16],
    [6, 14, 18],
    [7, 11, 15],
    [7, 12, 16],
    [8, 11, 17],
    [8, 12, 18],
    [9, 13, 15],
    [9, 14, 16],
    [10, 13, 17],
    [10, 14, 18],
];

/// Three base solutions and their blend weights for one direction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Basis {
    /// Index into [`FACES`].
    pub face: usize,
    /// Lattice direction indices (1..=18) of the face's vertices.
    pub indices: [usize; 3],
    /// Barycentric weights, non-negative, summing to 1.
    pub weights: [f64; 3],
}

/// O(1) closed form (docs/lighting-model.md, "Base solutions and the basis polyhedron"). Equals the barycentric
/// coordinates of the ray-face hit, normalised to sum 1.
pub fn select(dir: [f64; 3]) -> Result<Basis> {
    if !dir.iter().all(|v| v.is_finite()) || dir.iter().all(|&v| v == 0.0) {
        return Err(Error::invalid(
            "direction",
            format!("{dir:?}"),
            "must be finite and non-zero",
        ));
    }
    let a = dir.map(f64::abs);
    let s = dir.map(|v| if v < 0.0 { -1 } else { 1 });
    // m: largest component; o1 < o2 the others (ties broken by axis order, which only
    // matters on a face boundary, where the tied weight is zero either way).
    let m = if a[0] >= a[1] && a[0] >= a[2] {
        0
    } else if a[1] >= a[2] {
        1
    } else {
        2
    };
    let (o1, o2) = match m {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let axis = |k: usize| {
        let mut c = [0; 3];
        c[k] = s[k];
        c
    };
    let edge = |k: usize, l: usize| {
        let mut c = [0; 3];
        c[k] = s[k];
        c[l] = s[l];
        c
    };
    let r2 = std::f64::consts::SQRT_2;
    let (verts, raw) = if a[m] >= a[o1] + a[o2] {
        (
            [axis(m), edge(m, o1), edge(m, o2)],
            [a[m] - a[o1] - a[o2], r2 * a[o1], r2 * a[o2]],
        )
    } else {
        (
            [edge(0, 1), edge(0, 2), edge(1, 2)],
            [
                (a[0] + a[1] - a[2]) / r2,
                (a[0] - a[1] + a[2]) / r2,
                (-a[0] + a[1] + a[2]) / r2,
            ],
        )
    };
    let sum: f64 = raw.iter().sum();
    let weights = raw.map(|w| (w / sum).max(0.0));
    let indices = verts.map(|c| index_of(c).expect("hull vertex is a lattice direction"));
    Ok(Basis {
        face: face_of(indices),
        indices,
        weights,
    })
}

fn face_of(indices: [usize; 3]) -> usize {
    let mut key = indices;
    key.sort_unstable();
    FACES
        .iter()
        .position(|f| *f == key)
        .expect("closed form picks a hull face")
}

/// Brute force over all 32 faces: the face whose cone contains `dir`, with the barycentric
/// coordinates of the ray-plane hit. For tests; `tol` admits directions on face boundaries.
pub fn select_brute_force(dir: [f64; 3], tol: f64) -> Option<Basis> {
    for (face, f) in FACES.iter().enumerate() {
        let [p, q, r] = f.map(unit);
        // Solve dir = x p + y q + z r by Cramer's rule.
        let det = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
            a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0])
        };
        let d = det(p, q, r);
        let x = [det(dir, q, r) / d, det(p, dir, r) / d, det(p, q, dir) / d];
        let sum: f64 = x.iter().sum();
        if x.iter().all(|&v| v >= -tol * sum.abs()) && sum > 0.0 {
            return Some(Basis {
                face,
                indices: *f,
                weights: x.map(|v| (v / sum).max(0.0)),
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_are_distinct_sorted_triangles() {
        for (k, f) in FACES.iter().enumerate() {
            assert!(f[0] < f[1] && f[1] < f[2]);
            assert!(!FACES[..k].contains(f));
        }
    }

    #[test]
    fn vertex_and_edge_directions_give_zero_weights_not_nan() {
        for d in [
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, -1.0, -1.0],
            [2.0, 1.0, 1.0],
            [1.0, 1.0, 1.0],
        ] {
            let b = select(d).unwrap();
            assert!(
                b.weights.iter().all(|w| w.is_finite() && *w >= 0.0),
                "{d:?}: {b:?}"
            );
            assert!((b.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        let b = select([0.0, 0.0, -3.0]).unwrap();
        assert_eq!((b.indices[0], b.weights[0]), (6, 1.0));
        assert!(select([0.0; 3]).is_err());
        assert!(select([f64::NAN, 0.0, 1.0]).is_err());
    }
}
