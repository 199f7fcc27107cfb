//! What the ground receives, stored as a bake's bottom layer.
//!
//! In a lattice with a ground the bottom layer lies half a cell below the ground's surface, so
//! no fragment of the plant needs it: samplers of such bakes start at the first interior layer
//! (kernels/bake_sample.cl, compress::blocks). The layer holds instead, per node, the downward
//! flux F that reached the ground (`sum_{c_iz < 0} f_i |c_iz|`, in the sun's units: a unit
//! vertical beam has F = 1), so that shading lights the ground under a crown with the light
//! the crown sends down: for B_0 all of it (the sky under the crown), for B_j (j > 0) of a
//! bake of scattered light only what was scattered, the beam left out as it is everywhere else
//! (the ground's direct sunlight is traced).
//!
//! A ground node of the solved state holds the arrivals from above in its downward
//! directions, its held values on the horizon (and rest), and `4 a F w_i` upward, whose sum
//! is `a F` (lattice/grid.rs). Every downward direction has |c_z| = 1, so the node's density is
//! `(1 + a) F + H`, H the held values summed: F follows exactly from the density a solve
//! returns.

use crate::lattice::d3q19::{C, Q};
use crate::lattice::grid::{ground_held, Dims};
use crate::solve::problem::{first_sampled, Problem};
use crate::solve::uncollided::transmitted;

/// The bottom layer (nx * ny values) of a solution of `problem` whose solved density is
/// `density`: per ground node the downward flux it received, minus, where `beam` is given
/// (direction j's start field, bake::finish_unit's), the uncollided beam's share of it. Nodes
/// of the side faces copy their interior neighbour. None when the problem has no ground.
pub fn received(
    problem: &Problem,
    density: &[f32],
    beam: Option<(usize, &[f32])>,
) -> Option<Vec<f32>> {
    let a = problem.boundary.ground()? as f64;
    let held = ground_held(&problem.boundary)?;
    let d = problem.dims;
    let first = first_sampled(problem.omega.transport);
    let h: f64 = (first..Q)
        .filter(|&i| C[i][2] == 0)
        .map(|i| held[i] as f64)
        .sum();
    let sigma_t = problem.omega.medium.sigma_t();
    let mut out = vec![0.0f32; d.nx * d.ny];
    for y in 1..d.ny - 1 {
        for x in 1..d.nx - 1 {
            let k = d.index(x, y, 0);
            let mut f = (density[k] as f64 - h) / (1.0 + a);
            if let Some((j, u)) = beam.filter(|(j, _)| C[*j][2] < 0) {
                f -= arriving(d, &problem.nu, sigma_t, j, u, x, y);
            }
            out[k] = f.max(0.0) as f32;
        }
    }
    // Side nodes are held, not ground: they copy the nearest ground node.
    for y in 0..d.ny {
        for x in 0..d.nx {
            let (cx, cy) = (x.clamp(1, d.nx - 2), y.clamp(1, d.ny - 2));
            if (cx, cy) != (x, y) {
                out[d.index(x, y, 0)] = out[d.index(cx, cy, 0)];
            }
        }
    }
    Some(out)
}

/// The uncollided beam along `j` (downward) arriving at ground node (x, y, 0): its start field
/// `u` at the node it comes from, less what that node's matter takes (the march's own step).
/// Every downward direction has |c_z| = 1, so this is its flux.
fn arriving(d: Dims, nu: &[f32], sigma_t: f64, j: usize, u: &[f32], x: usize, y: usize) -> f64 {
    let c = C[j];
    let s = d.index(
        (x as i64 - c[0] as i64) as usize,
        (y as i64 - c[1] as i64) as usize,
        1,
    );
    transmitted(u[s], nu[s], sigma_t, j)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::grid::Boundary;
    use crate::lattice::omega::{Medium, Omega, Transport};
    use crate::solve::reference::ReferenceStepper;
    use crate::solve::stepper::Stepper;

    fn solve(nu: Vec<f32>, d: Dims, boundary: Boundary) -> (Problem, Vec<f32>) {
        let omega = Omega::new(
            Medium::new(0.5, 0.5, 0.0).unwrap(),
            Transport::Absorbing,
            0.6,
        )
        .unwrap();
        let p = Problem::from_beams(d, nu, omega, boundary, 1.0, None).unwrap();
        let mut s = ReferenceStepper::new(&p);
        s.step(200).unwrap();
        let rho = s.density(first_sampled(p.omega.transport)).unwrap();
        (p, rho)
    }

    #[test]
    fn the_open_ground_receives_the_beam_and_the_whole_sky() {
        let d = Dims::new(8, 7, 6).unwrap();
        let a = 0.5;
        // B_0: five downward directions at 1.
        let (p, rho) = solve(vec![0.0; d.nodes()], d, Boundary::base_over_ground(0, a));
        let g = received(&p, &rho, None).unwrap();
        assert!(g.iter().all(|v| (v - 5.0).abs() < 1e-4), "{g:?}");
        // An oblique downward base: the beam's flux is 1, and nothing is scattered.
        for j in [6usize, 12, 18] {
            let (p, rho) = solve(vec![0.0; d.nodes()], d, Boundary::base_over_ground(j, a));
            let total = received(&p, &rho, None).unwrap();
            assert!(
                total.iter().all(|v| (v - 1.0).abs() < 1e-4),
                "B_{j}: {total:?}"
            );
            let u = p.initial_direction(j);
            let scattered = received(&p, &rho, Some((j, &u))).unwrap();
            assert!(
                scattered.iter().all(|v| v.abs() < 1e-4),
                "B_{j}: {scattered:?}"
            );
        }
    }

    #[test]
    fn a_crown_sends_scattered_light_down_and_shades_the_sky() {
        let d = Dims::new(11, 11, 9).unwrap();
        let mut nu = vec![0.0f32; d.nodes()];
        for z in 4..7 {
            for y in 3..8 {
                for x in 3..8 {
                    nu[d.index(x, y, z)] = 0.5;
                }
            }
        }
        let (p, rho) = solve(nu.clone(), d, Boundary::base_over_ground(6, 0.3));
        let u = p.initial_direction(6);
        let scattered = received(&p, &rho, Some((6, &u))).unwrap();
        let under = scattered[d.index(5, 5, 0)];
        assert!(under > 0.01, "scattered light under the crown: {under}");
        // The beam under the crown is shaded by 0.5^3 and taken out: what is left is scattered.
        let total = received(&p, &rho, None).unwrap()[d.index(5, 5, 0)];
        assert!(
            (total - under - 0.125).abs() < 1e-4,
            "{total} = {under} + 0.125"
        );
        let (p0, rho0) = solve(nu, d, Boundary::base_over_ground(0, 0.3));
        let sky = received(&p0, &rho0, None).unwrap();
        let (open, under) = (sky[d.index(1, 1, 0)], sky[d.index(5, 5, 0)]);
        assert!(
            under < open - 0.5,
            "the sky under the crown {under}, in the open {open}"
        );
    }
}
