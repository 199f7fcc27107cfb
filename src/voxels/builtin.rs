//! A built-in plant density: a 10 m broadleaf crown of leaf clumps inside an ellipsoid, z up,
//! deterministic. It is what `forestcl bake` solves when no model is given.
//!
//! Density per node follows [`leaf_density`] for the leaf area a cell of a clump holds,
//! `A = LAD lambda^3` for a leaf area density LAD (m^2 per m^3).

use super::voxelize::leaf_density;
use crate::lattice::grid::Dims;
use crate::random::SplitMix64;

/// Height of the built-in crown's lattice cube, in metres.
pub const HEIGHT_M: f64 = 10.0;
/// Leaf area density inside a clump, m^2/m^3 (dense broadleaf foliage is 1-5).
pub const CLUMP_LAD: f64 = 3.0;

/// `(centre, radius)` of the leaf clumps, in unit-cube coordinates.
fn clumps() -> Vec<([f64; 3], f64)> {
    let mut s = SplitMix64(0x5EED_F0E5_7C1D);
    let (c, r) = ([0.5, 0.5, 0.6], [0.34, 0.34, 0.26]);
    let mut out = Vec::new();
    while out.len() < 90 {
        let p = [
            2.0 * s.uniform() - 1.0,
            2.0 * s.uniform() - 1.0,
            2.0 * s.uniform() - 1.0,
        ];
        if p.iter().map(|v| v * v).sum::<f64>() > 1.0 {
            continue;
        }
        let radius = 0.04 + 0.06 * s.uniform();
        out.push((
            [c[0] + r[0] * p[0], c[1] + r[1] * p[1], c[2] + r[2] * p[2]],
            radius,
        ));
    }
    out
}

/// The crown's density on an `n`^3 lattice (compact layout).
pub fn builtin_crown(n: usize) -> (Dims, Vec<f32>) {
    let dims = Dims::cube(n).expect("built-in crown lattice size");
    let lambda = HEIGHT_M / n as f64;
    // A clump cell holds LAD lambda^3 of leaf area.
    let nu_clump = leaf_density(CLUMP_LAD * lambda.powi(3), lambda);
    let clumps = clumps();
    let mut nu = vec![0.0f32; dims.nodes()];
    for z in 1..n - 1 {
        for y in 1..n - 1 {
            for x in 1..n - 1 {
                let p = [
                    (x as f64 + 0.5) / n as f64,
                    (y as f64 + 0.5) / n as f64,
                    (z as f64 + 0.5) / n as f64,
                ];
                let inside = clumps.iter().filter(|(c, r)| {
                    (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2) < r * r
                });
                // Overlapping clumps add leaf area: nu = 1 - (1 - nu_clump)^k.
                let k = inside.count() as i32;
                if k > 0 {
                    nu[dims.index(x, y, z)] = (1.0 - (1.0 - nu_clump).powi(k)) as f32;
                }
            }
        }
    }
    (dims, nu)
}

#[cfg(test)]
mod tests {
    #[test]
    fn crown_is_deterministic_padded_and_in_range() {
        let (d, a) = super::builtin_crown(24);
        let (_, b) = super::builtin_crown(24);
        assert_eq!(a, b);
        assert!(a.iter().all(|v| (0.0..=1.0).contains(v)));
        assert!(a.iter().any(|&v| v > 0.0));
        for (k, v) in a.iter().enumerate() {
            let [x, y, z] = d.coords(k);
            if d.is_boundary(x, y, z) {
                assert_eq!(*v, 0.0);
            }
        }
    }
}
