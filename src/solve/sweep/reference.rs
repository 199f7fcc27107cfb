//! Plain-Rust reference of the sweep kernels (kernels/lb_sweep.cl): the sources from the
//! dense Omega (not the kernel's class sums) and the same line walk, all in f64, so it also
//! tells how far an f32 solve's rounding leaves it from the fixed point. Tests compare the
//! kernels to it, and both to time stepping's fixed point.

use super::lines::{lines, Line};
use super::{diagonals, Change, Sweeper};
use crate::error::Result;
use crate::lattice::d3q19::W;
use crate::lattice::d3q19::{is_axial, C, Q};
use crate::lattice::grid::{Boundary, Dims};
use crate::lattice::oblique::edge_density;
use crate::solve::problem::{Problem, Start};

pub struct ReferenceSweeper {
    dims: Dims,
    nu: Vec<f32>,
    m: [[f64; Q]; Q],
    /// Second material: per-node share and its Omega.
    mix: Option<(Vec<f32>, [[f64; Q]; Q])>,
    boundary: Boundary,
    /// `1 + nu_i Omega_ii` per node for axial and edge directions.
    diag: [Vec<f64>; 2],
    /// Lines per direction (index 0 unused).
    lines: Vec<Vec<Line>>,
    f: Vec<f64>,
    s: Vec<f64>,
    first: usize,
    region: Option<Vec<bool>>,
    rho: Vec<f64>,
    prev: Vec<f64>,
    /// Density of the start state, once the first pass recorded it.
    start: Vec<f64>,
    /// The start field of the direction the problem keeps.
    kept: Option<Vec<f32>>,
}

impl ReferenceSweeper {
    pub fn new(problem: &Problem) -> Self {
        let d = problem.dims;
        let n = d.nodes();
        let f = problem.initial();
        let kept = match problem.start {
            Start::Uncollided { keep: Some(j), .. } => Some(f[j * n..(j + 1) * n].to_vec()),
            _ => None,
        };
        ReferenceSweeper {
            dims: d,
            nu: problem.nu.clone(),
            m: problem.omega.m,
            mix: problem
                .mixture
                .as_ref()
                .map(|x| (x.share.clone(), x.omega.m)),
            boundary: problem.boundary,
            diag: diagonals(problem).map(|v| v.into_iter().map(f64::from).collect()),
            lines: (0..Q)
                .map(|i| match i {
                    0 => Vec::new(),
                    _ => lines(d, i, &problem.boundary),
                })
                .collect(),
            f: f.iter().map(|&v| v as f64).collect(),
            s: vec![0.0; Q * n],
            first: problem.first_sampled_direction(),
            region: problem.sampled_region(),
            rho: vec![0.0; n],
            prev: vec![0.0; n],
            start: Vec::new(),
            kept,
        }
    }

    /// Sources of node k, and f_0 at its local fixed point.
    fn source(&mut self, k: usize) {
        let n = self.dims.nodes();
        let v = self.nu[k] as f64;
        if v == 0.0 {
            (1..Q).for_each(|i| self.s[i * n + k] = 0.0);
            return;
        }
        let ve = edge_density(self.nu[k]) as f64;
        let nu_of = |j: usize| if j == 0 || is_axial(j) { v } else { ve };
        let (m, mix) = (&self.m, self.mix.as_ref());
        let row = |i: usize, j: usize| match mix {
            Some((share, m2)) => {
                let w = share[k] as f64;
                (1.0 - w) * m[i][j] + w * m2[i][j]
            }
            None => m[i][j],
        };
        let f: [f64; Q] = std::array::from_fn(|j| self.f[j * n + k]);
        let mut f0 = f[0];
        let loss = -nu_of(0) * row(0, 0);
        if loss > 0.0 {
            f0 = (1..Q).map(|j| nu_of(j) * row(0, j) * f[j]).sum::<f64>() / loss;
            self.f[k] = f0;
        }
        for i in 1..Q {
            let others: f64 = (1..Q)
                .filter(|&j| j != i)
                .map(|j| nu_of(j) * row(i, j) * f[j])
                .sum();
            self.s[i * n + k] = others + nu_of(0) * row(i, 0) * f0;
        }
    }

    fn sweep(&mut self, i: usize) {
        let d = self.dims;
        let n = d.nodes();
        let c = C[i];
        let step = c[0] as i64 + d.nx as i64 * (c[1] as i64 + d.ny as i64 * c[2] as i64);
        let diag = &self.diag[if is_axial(i) { 0 } else { 1 }];
        for l in &self.lines[i] {
            let mut at = l.start;
            let mut v = self.f[i * n + at];
            for _ in 0..l.stored() {
                v = (diag[at] * v + self.s[i * n + at]).max(0.0);
                at = (at as i64 + step) as usize;
                self.f[i * n + at] = v;
            }
        }
    }

    fn ground(&mut self, albedo: f32) {
        let d = self.dims;
        let n = d.nodes();
        for y in 1..d.ny - 1 {
            for x in 1..d.nx - 1 {
                let k = d.index(x, y, 0);
                let flux: f64 = (1..Q)
                    .filter(|&i| C[i][2] < 0)
                    .map(|i| self.f[i * n + k] * (-C[i][2]) as f64)
                    .sum();
                for i in (1..Q).filter(|&i| C[i][2] > 0) {
                    self.f[i * n + k] = 4.0 * albedo as f64 * flux * W[i];
                }
            }
        }
    }
}

impl ReferenceSweeper {
    fn density64(&self, first: usize) -> Vec<f64> {
        let n = self.dims.nodes();
        (0..n)
            .map(|k| (first..Q).map(|i| self.f[i * n + k]).sum())
            .collect()
    }
}

impl Sweeper for ReferenceSweeper {
    fn pass(&mut self) -> Result<()> {
        let n = self.dims.nodes();
        self.rho = self.density64(self.first);
        for k in 0..n {
            self.source(k);
        }
        for i in (1..Q).filter(|&i| C[i][2] < 0) {
            self.sweep(i);
        }
        if let Some(a) = self.boundary.ground() {
            self.ground(a);
        }
        for i in (1..Q).filter(|&i| C[i][2] >= 0) {
            self.sweep(i);
        }
        Ok(())
    }

    fn change(&mut self) -> Result<Change> {
        if self.start.is_empty() {
            self.start = self.rho.clone();
        }
        let inside = |k: usize| self.region.as_ref().is_none_or(|m| m[k]);
        let c = (0..self.rho.len())
            .filter(|&k| inside(k))
            .fold(Change::default(), |c, k| Change {
                diff: c.diff.max((self.rho[k] - self.prev[k]).abs()),
                scale: c.scale.max(self.rho[k].abs()),
                scattered: c.scattered.max((self.rho[k] - self.start[k]).abs()),
            });
        std::mem::swap(&mut self.prev, &mut self.rho);
        Ok(c)
    }

    fn density(&mut self, first: usize) -> Result<Vec<f32>> {
        Ok(self
            .density64(first)
            .into_iter()
            .map(|v| v as f32)
            .collect())
    }

    fn state(&mut self) -> Result<Vec<f32>> {
        Ok(self.f.iter().map(|&v| v as f32).collect())
    }

    fn kept_start(&mut self) -> Option<Vec<f32>> {
        self.kept.take()
    }

    fn reset(&mut self, problem: &Problem) -> Result<bool> {
        *self = ReferenceSweeper::new(problem);
        Ok(true)
    }
}
