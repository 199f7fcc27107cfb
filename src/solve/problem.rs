//! What a lattice solve is asked to do: geometry, matter, optics, boundary and start state.

use std::borrow::Cow;

use crate::error::{Error, Result};
use crate::lattice::d3q19::Q;
use crate::lattice::grid::{effective_density, for_each_held, impose_boundary, Boundary, Dims};
use crate::lattice::omega::{Omega, Transport};
use crate::solve::uncollided::{beam, uncollided_start};

/// Where a solve starts.
#[derive(Clone, Debug)]
pub enum Start {
    /// A given state, compact SoA, boundary nodes at their held values.
    State(Vec<f32>),
    /// The uncollided beams of the fixed boundary (solve/uncollided.rs) for this extinction;
    /// the solve hands back direction `keep`'s start field (SteadyState::start), the beam a
    /// bake subtracts.
    Uncollided { sigma_t: f64, keep: Option<usize> },
}

/// One linear transport problem at one wavelength.
#[derive(Clone, Debug)]
pub struct Problem {
    pub dims: Dims,
    /// Density nu in [0, 1] per node, compact layout.
    pub nu: Vec<f32>,
    pub omega: Omega,
    /// A second material (wood beside leaves); None when every node holds one material.
    pub mixture: Option<Mixture>,
    pub boundary: Boundary,
    pub start: Start,
    /// Also return the steady state's flux vector (SteadyState::moment).
    pub moment: bool,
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
        let nu = effective_density(dims, &boundary, nu);
        Problem {
            dims,
            nu,
            omega,
            mixture: None,
            boundary,
            start: Start::State(initial),
            moment: false,
        }
    }

    /// A problem that starts from the uncollided beams of its fixed boundary through a medium
    /// of extinction `sigma_t` (what bakes use): [`Problem::initial`] builds them on the host,
    /// the OpenCL sweep marches them on the device instead (no 19-field upload per solve).
    pub fn from_beams(
        dims: Dims,
        nu: Vec<f32>,
        omega: Omega,
        boundary: Boundary,
        sigma_t: f64,
        keep: Option<usize>,
    ) -> Result<Self> {
        if boundary.values().is_none() {
            return Err(Error::invalid(
                "boundary",
                "periodic",
                "uncollided beams start from a fixed boundary",
            ));
        }
        if keep.is_some_and(|j| j >= Q) {
            return Err(Error::invalid(
                "kept direction",
                keep.unwrap_or(0),
                "must be < 19",
            ));
        }
        if !(sigma_t.is_finite() && sigma_t >= 0.0) {
            return Err(Error::invalid(
                "extinction sigma_t",
                sigma_t,
                "must be >= 0",
            ));
        }
        assert_eq!(
            nu.len(),
            dims.nodes(),
            "density field does not match the lattice"
        );
        let nu = effective_density(dims, &boundary, nu);
        Ok(Problem {
            dims,
            nu,
            omega,
            mixture: None,
            boundary,
            start: Start::Uncollided { sigma_t, keep },
            moment: false,
        })
    }

    /// The start state, compact SoA `f[i * nodes + n]`, boundary nodes at their held values.
    pub fn initial(&self) -> Cow<'_, [f32]> {
        match &self.start {
            Start::State(f) => Cow::Borrowed(f),
            Start::Uncollided { sigma_t, .. } => {
                let mut f = uncollided_start(self.dims, &self.nu, *sigma_t, &self.boundary);
                impose_boundary(self.dims, &self.boundary, &mut f);
                Cow::Owned(f)
            }
        }
    }

    /// The direction whose start field a solve hands back (Start::Uncollided's `keep`).
    pub fn kept_direction(&self) -> Option<usize> {
        match self.start {
            Start::Uncollided { keep, .. } => keep,
            Start::State(_) => None,
        }
    }

    /// Direction `j`'s slice of [`Problem::initial`], built alone: one march instead of every
    /// held direction's (what a bake subtracts from each solution).
    pub fn initial_direction(&self, j: usize) -> Vec<f32> {
        let n = self.dims.nodes();
        let (sigma_t, bc) = match (&self.start, self.boundary.values()) {
            (Start::State(f), _) => return f[j * n..(j + 1) * n].to_vec(),
            (Start::Uncollided { sigma_t, .. }, Some(bc)) => (*sigma_t, bc),
            (Start::Uncollided { .. }, None) => unreachable!("from_beams needs a fixed boundary"),
        };
        let mut u = if j > 0 && bc[j] != 0.0 {
            let mut u = beam(self.dims, &self.nu, sigma_t, j, &self.boundary);
            u.iter_mut().for_each(|v| *v *= bc[j]);
            u
        } else {
            vec![0.0; n]
        };
        for_each_held(self.dims, &self.boundary, |k, v| u[k] = v[j]);
        u
    }

    /// Adds a second material: node k's interactions meet it with chance `share[k]`, so its
    /// collision is `(1 - share) Omega + share second` (lattice/collision.rs, `K_MIXED`).
    pub fn with_mixture(mut self, share: Vec<f32>, second: Omega) -> Result<Self> {
        if share.len() != self.dims.nodes() {
            return Err(Error::invalid(
                "material share",
                share.len(),
                "needs one value per lattice node",
            ));
        }
        if let Some(v) = share.iter().find(|v| !(0.0..=1.0).contains(*v)) {
            return Err(Error::invalid("material share", v, "must lie in [0, 1]"));
        }
        if second.transport != self.omega.transport {
            return Err(Error::invalid(
                "second material",
                format!("{:?}", second.transport),
                "both materials need the same transport",
            ));
        }
        self.mixture = Some(Mixture {
            share,
            omega: second,
        });
        Ok(self)
    }

    /// Which directions the sampled density sums: all 19 for `seed` (f_0 holds photons that
    /// will be re-emitted), the 18 moving ones for `absorbing` (f_0 only records absorption).
    pub fn first_sampled_direction(&self) -> usize {
        first_sampled(self.omega.transport)
    }

    /// Nodes a fragment can sample: those holding matter, grown by one node on every side (the
    /// trilinear footprint). The convergence check looks only there: far from the plant the
    /// field is never sampled, yet light fronts crossing empty space keep it changing for
    /// about one lattice crossing. `None` when that is the whole lattice or nothing holds matter.
    pub fn sampled_region(&self) -> Option<Vec<bool>> {
        let d = self.dims;
        let mut mask: Vec<bool> = self.nu.iter().map(|&v| v > 0.0).collect();
        if !mask.iter().any(|&m| m) {
            return None;
        }
        // Separable dilation: along x, then y, then z.
        let strides = [1, d.nx, d.nx * d.ny];
        let extents = [d.nx, d.ny, d.nz];
        for axis in 0..3 {
            let src = mask.clone();
            for k in 0..d.nodes() {
                let c = d.coords(k)[axis];
                let lo = c > 0 && src[k - strides[axis]];
                let hi = c + 1 < extents[axis] && src[k + strides[axis]];
                mask[k] = src[k] || lo || hi;
            }
        }
        if mask.iter().all(|&m| m) {
            None
        } else {
            Some(mask)
        }
    }

    /// Steps before light from a fixed boundary has reached every node of `region` (all nodes
    /// if None): the largest distance, in steps, from such a node to the boundary layer. Until
    /// then an unchanged field only means no light has arrived, so no solve may stop earlier.
    pub fn arrival_steps(&self, region: Option<&[bool]>) -> usize {
        if self.boundary.values().is_none() {
            return 0;
        }
        let d = self.dims;
        (0..d.nodes())
            .filter(|&k| region.map(|m| m[k]).unwrap_or(true))
            .map(|k| {
                let [x, y, z] = d.coords(k);
                x.min(d.nx - 1 - x)
                    .min(y.min(d.ny - 1 - y))
                    .min(z.min(d.nz - 1 - z))
            })
            .max()
            .unwrap_or(0)
    }
}

/// A second material on the lattice and where it is.
#[derive(Clone, Debug)]
pub struct Mixture {
    /// Per node (compact layout), the share of interactions with this material, in [0, 1].
    pub share: Vec<f32>,
    pub omega: Omega,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::omega::Medium;

    #[test]
    fn one_directions_start_is_that_slice_of_the_whole_start() {
        let d = Dims::new(7, 6, 5).unwrap();
        let nu: Vec<f32> = (0..d.nodes())
            .map(|k| ((k * 37) % 11) as f32 * 0.045)
            .collect();
        let omega = Omega::new(
            Medium::new(0.3, 0.7, 0.0).unwrap(),
            Transport::Absorbing,
            0.5,
        )
        .unwrap();
        let n = d.nodes();
        for j in [0, 1, 6, 9, 12, 17] {
            for boundary in [
                Boundary::base(j.max(1)),
                Boundary::base_over_ground(j.max(1), 0.4),
            ] {
                let p =
                    Problem::from_beams(d, nu.clone(), omega.clone(), boundary, 1.0, None).unwrap();
                let all = p.initial();
                for i in [0, j, 5, 13] {
                    assert_eq!(
                        p.initial_direction(i),
                        &all[i * n..(i + 1) * n],
                        "{i} of {j}"
                    );
                }
            }
        }
    }

    #[test]
    fn sampled_region_is_matter_grown_by_one_node() {
        let d = Dims::cube(7).unwrap();
        let mut nu = vec![0.0f32; d.nodes()];
        nu[d.index(3, 2, 4)] = 0.5;
        let omega = Omega::new(
            Medium::new(0.5, 0.5, 0.0).unwrap(),
            Transport::Absorbing,
            1.0,
        )
        .unwrap();
        let p = Problem::new(
            d,
            nu,
            omega.clone(),
            Boundary::vacuum(),
            vec![0.0; Q * d.nodes()],
        );
        let m = p.sampled_region().unwrap();
        assert_eq!(m.iter().filter(|&&v| v).count(), 27);
        assert!(m[d.index(2, 1, 3)] && m[d.index(4, 3, 5)] && !m[d.index(5, 2, 4)]);
        let empty = Problem::new(
            d,
            vec![0.0; d.nodes()],
            omega,
            Boundary::vacuum(),
            vec![0.0; Q * d.nodes()],
        );
        assert!(empty.sampled_region().is_none());
    }
}
