//! The uncollided beam: photons that entered along `c_j` and never interacted, attenuated by
//! `(1 - nu_j sigma_t)` per node crossed, nu_j the node's density for c_j's step
//! (lattice/oblique.rs). It is the exact steady state of the lattice with
//! scattering and re-emission switched off, found here in one march instead of a solve.
//!
//! Uses: the warm start of every base solution, and the part a bake subtracts so that the
//! renderer's direct light (shadow rays toward the sun) is not counted twice (docs/lighting-model.md, defect 5).

use crate::lattice::d3q19::{is_axial, C, Q};
use crate::lattice::grid::{Boundary, Dims};
use crate::lattice::oblique::edge_density;

/// Uncollided density along direction `j` (1..18) with a boundary value of 1, for a medium of
/// extinction `sigma_t`, per node (compact layout). Boundary nodes hold 1; `nu` there is ignored.
pub fn uncollided(dims: Dims, nu: &[f32], sigma_t: f64, j: usize) -> Vec<f32> {
    beam(dims, nu, sigma_t, j, &Boundary::vacuum())
}

/// What is left of beam `u` along direction `j` after one step from a node of density `nu`:
/// `u (1 - nu_j sigma_t)`, nu_j the chance that the step meets the node's matter.
pub(crate) fn transmitted(u: f32, nu: f32, sigma_t: f64, j: usize) -> f64 {
    let nu_j = if is_axial(j) { nu } else { edge_density(nu) } as f64;
    (u as f64 * (1.0 - nu_j * sigma_t)).max(0.0)
}

/// [`uncollided`] under `boundary`: a ground's nodes (Boundary::is_ground_node) send no beam.
pub(crate) fn beam(
    dims: Dims,
    nu: &[f32],
    sigma_t: f64,
    j: usize,
    boundary: &Boundary,
) -> Vec<f32> {
    assert!((1..Q).contains(&j));
    let c = C[j];
    let mut u = vec![0.0f32; dims.nodes()];
    // Visit nodes so that r - c_j comes before r: each axis runs along the sign of c_j.
    let order = |n: usize, s: i32| -> Box<dyn Iterator<Item = usize>> {
        if s < 0 {
            Box::new((0..n).rev())
        } else {
            Box::new(0..n)
        }
    };
    for z in order(dims.nz, c[2]) {
        for y in order(dims.ny, c[1]) {
            for x in order(dims.nx, c[0]) {
                let k = dims.index(x, y, z);
                if dims.is_boundary(x, y, z) {
                    u[k] = if boundary.is_ground_node(dims, x, y, z) {
                        0.0
                    } else {
                        1.0
                    };
                    continue;
                }
                let (sx, sy, sz) = (x as i32 - c[0], y as i32 - c[1], z as i32 - c[2]);
                let s = dims.index(sx as usize, sy as usize, sz as usize);
                let nu_s = match dims.is_boundary(sx as usize, sy as usize, sz as usize) {
                    true => 0.0,
                    false => nu[s],
                };
                u[k] = transmitted(u[s], nu_s, sigma_t, j) as f32;
            }
        }
    }
    u
}

/// A start state with the uncollided beams of a fixed boundary already in place:
/// `f_i = bc_i U_i` for every moving direction with a non-zero boundary value, 0 elsewhere
/// (compact SoA). Exact in empty space, so a solve only has to add the scattered light. The
/// marches run in parallel.
pub fn uncollided_start(dims: Dims, nu: &[f32], sigma_t: f64, boundary: &Boundary) -> Vec<f32> {
    use rayon::prelude::*;
    let bc = boundary.values().expect("a fixed boundary");
    let n = dims.nodes();
    let mut f = vec![0.0f32; Q * n];
    f.par_chunks_mut(n)
        .enumerate()
        .filter(|&(i, _)| i > 0 && bc[i] != 0.0)
        .for_each(|(i, out)| {
            for (o, u) in out.iter_mut().zip(beam(dims, nu, sigma_t, i, boundary)) {
                *o = bc[i] * u;
            }
        });
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beer_lambert_through_a_slab() {
        let d = Dims::cube(12).unwrap();
        let mut nu = vec![0.0f32; d.nodes()];
        for z in 0..12 {
            for y in 0..12 {
                for x in 4..7 {
                    nu[d.index(x, y, z)] = 0.5;
                }
            }
        }
        let u = uncollided(d, &nu, 0.4, 1); // +x through 3 nodes of nu sigma_t = 0.2
        assert_eq!(u[d.index(4, 5, 5)], 1.0);
        assert!((u[d.index(9, 5, 5)] - 0.8f32.powi(3)).abs() < 1e-6);
        let back = uncollided(d, &nu, 0.4, 2); // -x: the region x < 4 is behind the slab
        assert!((back[d.index(2, 5, 5)] - 0.8f32.powi(3)).abs() < 1e-6);
    }
}
