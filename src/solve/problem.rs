//! What a lattice solve is asked to do: geometry, matter, optics, boundary and start state.

use crate::lattice::d3q19::Q;
use crate::lattice::grid::{effective_density, impose_boundary, Boundary, Dims};
use crate::lattice::omega::{Omega, Transport};

/// One linear transport problem at one wavelength.
#[derive(Clone, Debug)]
pub struct Problem {
    pub dims: Dims,
    /// Density nu in [0, 1] per node, compact layout.
    pub nu: Vec<f32>,
    pub omega: Omega,
    pub boundary: Boundary,
    /// Start state, compact SoA `f[i * nodes + n]`; boundary nodes are overwritten with the
    /// fixed values.
    pub initial: Vec<f32>,
}

impl Problem {
    pub fn new(
        dims: Dims,
        nu: Vec<f32>,
        omega: Omega,
        boundary: Boundary,
        mut initial: Vec<f32>,
    ) -> Self {
        assert_eq!(
            nu.len(),
            dims.nodes(),
            "density field does not match the lattice"
        );
        assert_eq!(
            initial.len(),
            Q * dims.nodes(),
            "start state does not match the lattice"
        );
        impose_boundary(dims, &boundary, &mut initial);
        let nu = effective_density(dims, &boundary, &nu);
        Problem {
            dims,
            nu,
            omega,
            boundary,
            initial,
        }
    }

    /// Which directions the sampled density sums: all 19 for `seed` (f_0 holds photons that
    /// will be re-emitted), the 18 moving ones for `absorbing` (f_0 only records absorption).
    pub fn first_sampled_direction(&self) -> usize {
        first_sampled(self.omega.transport)
    }
}

pub fn first_sampled(t: Transport) -> usize {
    match t {
        Transport::Seed => 0,
        Transport::Absorbing => 1,
    }
}

/// Sum of directions `first..Q` per node of a compact SoA field.
pub fn density_of(f: &[f32], nodes: usize, first: usize) -> Vec<f32> {
    let mut rho = vec![0.0f32; nodes];
    for i in first..Q {
        for (r, v) in rho.iter_mut().zip(&f[i * nodes..(i + 1) * nodes]) {
            *r += v;
        }
    }
    rho
}
