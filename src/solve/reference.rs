//! Plain-Rust (rayon) reference of the kernel's update: the same eq. (2), written as a pull
//! over destination slices so threads never share a write. Tests compare the kernel to it.

use rayon::prelude::*;

use super::problem::{density_of, Problem};
use super::stepper::Stepper;
use crate::error::Result;
use crate::lattice::d3q19::{is_axial, C, Q};
use crate::lattice::grid::{down_flux, ground_emission, Boundary, Dims};
use crate::lattice::oblique::edge_density;

pub struct ReferenceStepper {
    dims: Dims,
    nu: Vec<f32>,
    m: [[f32; Q]; Q],
    /// Second material: per-node share and `Omega_2 - Omega_1`, as the kernel differences it.
    mix: Option<(Vec<f32>, [[f32; Q]; Q])>,
    boundary: Boundary,
    f: Vec<f32>,
    g: Vec<f32>,
    steps: usize,
}

impl ReferenceStepper {
    pub fn new(problem: &Problem) -> Self {
        let m = matrix(&problem.omega.m);
        let mix = problem.mixture.as_ref().map(|x| {
            let mut d = [[0.0; Q]; Q];
            for i in 0..Q {
                for j in 0..Q {
                    d[i][j] = x.omega.m[i][j] - problem.omega.m[i][j];
                }
            }
            (x.share.clone(), matrix(&d))
        });
        ReferenceStepper {
            dims: problem.dims,
            nu: problem.nu.clone(),
            m,
            mix,
            boundary: problem.boundary,
            f: problem.initial().into_owned(),
            g: vec![0.0; Q * problem.dims.nodes()],
            steps: 0,
        }
    }

    fn step_once(&mut self) {
        let d = self.dims;
        let n = d.nodes();
        let (f, nu, boundary) = (&self.f, &self.nu, self.boundary);
        let (m, mix) = (&self.m, self.mix.as_ref());
        // g is direction-major, so a z-plane is 19 separate slices: each thread fills its own
        // plane buffer and the planes are copied into g afterwards.
        let plane = d.nx * d.ny;
        let planes: Vec<Vec<f32>> = (0..d.nz)
            .into_par_iter()
            .map(|z| {
                let mut out = vec![0.0f32; Q * plane];
                for y in 0..d.ny {
                    for x in 0..d.nx {
                        let k = x + d.nx * y;
                        let held = boundary.values().filter(|_| d.is_boundary(x, y, z));
                        // Direction i arriving here: node r - c_i's collided value.
                        let arrive = |i: usize| {
                            let src = wrap(d, [x, y, z], C[i]);
                            let row = match mix {
                                Some((share, dm)) => {
                                    let w = share[src];
                                    std::array::from_fn(|j| m[i][j] + w * dm[i][j])
                                }
                                None => m[i],
                            };
                            collide_row(f, nu, &row, n, src, i)
                        };
                        if boundary.is_ground_node(d, x, y, z) {
                            // Ground: what arrives from above, reflected up (grid.rs).
                            let a = boundary.ground().expect("ground");
                            let flux = down_flux(arrive);
                            for i in 0..Q {
                                out[i * plane + k] = match C[i][2] {
                                    1 => ground_emission(a, flux, i),
                                    -1 => arrive(i),
                                    _ => held.expect("boundary")[i],
                                };
                            }
                            continue;
                        }
                        for i in 0..Q {
                            out[i * plane + k] = match held {
                                Some(bc) => bc[i],
                                None => arrive(i),
                            };
                        }
                    }
                }
                out
            })
            .collect();
        for (z, p) in planes.into_iter().enumerate() {
            for i in 0..Q {
                self.g[i * n + z * plane..i * n + (z + 1) * plane]
                    .copy_from_slice(&p[i * plane..(i + 1) * plane]);
            }
        }
        std::mem::swap(&mut self.f, &mut self.g);
        self.steps += 1;
    }
}

/// The node `r - c` (periodic wrap; under a fixed boundary the source of a non-boundary node is
/// always inside the lattice).
fn wrap(d: Dims, r: [usize; 3], c: [i32; 3]) -> usize {
    let w = |v: usize, c: i32, n: usize| ((v as i64 - c as i64).rem_euclid(n as i64)) as usize;
    d.index(
        w(r[0], c[0], d.nx),
        w(r[1], c[1], d.ny),
        w(r[2], c[2], d.nz),
    )
}

fn matrix(m: &[[f64; Q]; Q]) -> [[f32; Q]; Q] {
    m.map(|row| row.map(|v| v as f32))
}

/// Row `i` (given as `row`) of `f + Omega (nu_j f_j)` at node `k`, each column weighted by its
/// direction's density (lattice/oblique.rs), with the diagonal applied apart as in the kernel.
fn collide_row(f: &[f32], nu: &[f32], row: &[f32; Q], n: usize, k: usize, i: usize) -> f32 {
    let v = nu[k];
    let ve = edge_density(v);
    let nu_of = |j: usize| if j == 0 || is_axial(j) { v } else { ve };
    let mut acc = 0.0f32;
    for j in 0..Q {
        if j != i {
            acc += nu_of(j) * row[j] * f[j * n + k];
        }
    }
    f[i * n + k] * (1.0 + nu_of(i) * row[i]) + acc
}

impl Stepper for ReferenceStepper {
    fn step(&mut self, steps: usize) -> Result<()> {
        for _ in 0..steps {
            self.step_once();
        }
        Ok(())
    }

    fn density(&mut self, first: usize) -> Result<Vec<f32>> {
        Ok(density_of(&self.f, self.dims.nodes(), first))
    }

    fn state(&mut self) -> Result<Vec<f32>> {
        Ok(self.f.clone())
    }

    fn steps_taken(&self) -> usize {
        self.steps
    }

    fn reset(&mut self, problem: &Problem) -> Result<bool> {
        *self = ReferenceStepper::new(problem);
        Ok(true)
    }
}
