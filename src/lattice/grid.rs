//! Lattice geometry: dimensions, node indexing, boundary conditions and the padded storage
//! layout the kernels use.
//!
//! Compact layout (host side, .npy files): node `(x, y, z)` at `x + nx (y + ny z)`, x fastest.
//! Direction fields are SoA: `f[i * nodes + n]`.
//! Storage layout (device): one ghost node on every side, so that every real node reaches its 18
//! neighbours by a constant linear offset with no bounds checks (docs/platform.md: this is
//! what lets PoCL emit vector loads).

use super::d3q19::{C, Q, W};
use crate::error::{Error, Result};

/// Ghost nodes on each side of the device storage.
pub const GHOST: usize = 1;

/// Nodes one work-item of the fixed-boundary kernel updates along x, as explicit vector lanes
/// (`float8`). Storage rows are padded so the last group of lanes stays inside its row.
pub const LANES: usize = 8;

/// Largest supported lattice edge (keeps node counts well inside u32 per axis product).
pub const MAX_EDGE: usize = 1024;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Dims {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
}

impl Dims {
    pub fn new(nx: usize, ny: usize, nz: usize) -> Result<Self> {
        for (name, v) in [("nx", nx), ("ny", ny), ("nz", nz)] {
            if !(3..=MAX_EDGE).contains(&v) {
                return Err(Error::invalid(
                    "lattice size",
                    format!("{name} = {v}"),
                    &format!("each edge needs 3..={MAX_EDGE} nodes (boundary, interior, boundary)"),
                ));
            }
        }
        Ok(Dims { nx, ny, nz })
    }

    pub fn cube(n: usize) -> Result<Self> {
        Self::new(n, n, n)
    }

    pub fn nodes(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    pub fn as_array(&self) -> [usize; 3] {
        [self.nx, self.ny, self.nz]
    }

    pub fn index(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.nx * (y + self.ny * z)
    }

    pub fn coords(&self, n: usize) -> [usize; 3] {
        [
            n % self.nx,
            (n / self.nx) % self.ny,
            n / (self.nx * self.ny),
        ]
    }

    pub fn is_boundary(&self, x: usize, y: usize, z: usize) -> bool {
        x == 0 || y == 0 || z == 0 || x + 1 == self.nx || y + 1 == self.ny || z + 1 == self.nz
    }

    /// Storage extents: the ghost shell, with rows rounded up to whole groups of lanes so the
    /// last group of a row never reaches into the next one.
    pub fn padded(&self) -> [usize; 3] {
        [
            self.nx.div_ceil(LANES) * LANES + 2 * GHOST,
            self.ny + 2 * GHOST,
            self.nz + 2 * GHOST,
        ]
    }

    pub fn padded_nodes(&self) -> usize {
        let p = self.padded();
        p[0] * p[1] * p[2]
    }

    pub fn padded_index(&self, x: usize, y: usize, z: usize) -> usize {
        let p = self.padded();
        (x + GHOST) + p[0] * ((y + GHOST) + p[1] * (z + GHOST))
    }

    /// Bytes of device memory an in-place solve needs: the 19 directions, density, wood share
    /// and sampled density (padded, f32), and the read-back density.
    pub fn solve_bytes(&self) -> usize {
        (Q + 3) * self.padded_nodes() * 4 + self.nodes() * 4
    }

    /// Bytes of device memory a sweep solve needs: state and sources (19 directions each),
    /// density and its edge density, wood share, two diagonals, three densities (this pass,
    /// the last, the start) and the mask (padded, 4 bytes a node at most), and the read-back
    /// density.
    pub fn sweep_bytes(&self) -> usize {
        (2 * Q + 9) * self.padded_nodes() * 4 + self.nodes() * 4
    }
}

/// What happens at the outermost layer of nodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Boundary {
    /// Opposite faces are neighbours; every node is interior.
    Periodic,
    /// Boundary nodes are sources held at these values, every step; they hold no matter.
    Fixed([f32; Q]),
    /// A Lambertian ground of this albedo as the bottom face (z = 0) and the other faces held
    /// at `bc`: each step a ground node sends up `f_j = 4 a F w_j` (c_jz > 0) from the flux F
    /// arriving from above, which conserves the reflected flux `a F`
    /// (docs/lighting-model.md, "Ground plane"). Nodes of the bottom edges belong to the side
    /// faces and are held.
    Ground { bc: [f32; Q], albedo: f32 },
}

impl Boundary {
    /// Base solution `B_j`: `f_i = delta_ij` for j = 1..18; `B_0` (ambient): all ones.
    pub fn base(j: usize) -> Self {
        assert!(j < Q);
        let mut bc = [0.0; Q];
        if j == 0 {
            bc = [1.0; Q];
        } else {
            bc[j] = 1.0;
        }
        Boundary::Fixed(bc)
    }

    /// Empty space outside: nothing comes in.
    pub fn vacuum() -> Self {
        Boundary::Fixed([0.0; Q])
    }

    /// `B_j` (or `B_0`) over a ground of albedo `a`: no light arrives from below the ground
    /// except the beam of an upward `c_j` (a tilted instance's sun), and the held faces carry
    /// the open field's ground reflection `4 a F0 w_i` upward, F0 the boundary's downward flux.
    /// For B_0 the horizontal directions lie on the horizon, half of their share of the sky
    /// hidden by the ground: they hold 1/2.
    pub fn base_over_ground(j: usize, a: f32) -> Self {
        let mut bc = *Self::base(j).values().expect("fixed");
        for (i, v) in bc.iter_mut().enumerate() {
            if C[i][2] > 0 && i != j {
                *v = 0.0;
            } else if j == 0 && i > 0 && C[i][2] == 0 {
                *v = 0.5;
            }
        }
        let f0 = down_flux(|i| bc[i]);
        for (i, v) in bc.iter_mut().enumerate() {
            if C[i][2] > 0 {
                *v += ground_emission(a, f0, i);
            }
        }
        Boundary::Ground { bc, albedo: a }
    }

    pub fn values(&self) -> Option<&[f32; Q]> {
        match self {
            Boundary::Periodic => None,
            Boundary::Fixed(v) | Boundary::Ground { bc: v, .. } => Some(v),
        }
    }

    /// The ground's albedo, if the bottom face is a ground.
    pub fn ground(&self) -> Option<f32> {
        match self {
            Boundary::Ground { albedo, .. } => Some(*albedo),
            _ => None,
        }
    }

    /// True if node (x, y, z) is a ground node: on the bottom face and not on a side face.
    pub fn is_ground_node(&self, d: Dims, x: usize, y: usize, z: usize) -> bool {
        self.ground().is_some() && z == 0 && x > 0 && y > 0 && x + 1 < d.nx && y + 1 < d.ny
    }
}

/// Downward flux per unit area and step through a horizontal plane, `sum_{c_iz < 0} f_i |c_iz|`.
pub fn down_flux(f: impl Fn(usize) -> f32) -> f32 {
    (1..Q)
        .filter(|&i| C[i][2] < 0)
        .map(|i| f(i) * (-C[i][2]) as f32)
        .sum()
}

/// What a Lambertian ground of albedo `a` sends up direction `i` (c_iz > 0) for an arriving
/// downward flux `flux`: `4 a F w_i` (the upward weights' flux `sum w_i c_iz` is 1/4).
pub fn ground_emission(a: f32, flux: f32, i: usize) -> f32 {
    4.0 * a * flux * W[i] as f32
}

/// Point source at the centre node: `f_i = w_i` (i = 1..18), `f_0 = 0` (docs/lighting-model.md, diffusion limit).
pub fn point_source(dims: Dims) -> Vec<f32> {
    let n = dims.nodes();
    let mut f = vec![0.0f32; Q * n];
    let c = dims.index(dims.nx / 2, dims.ny / 2, dims.nz / 2);
    for i in 1..Q {
        f[i * n + c] = W[i] as f32;
    }
    f
}

/// A field with `value[i]` in direction `i` at every node.
pub fn uniform(dims: Dims, value: &[f32; Q]) -> Vec<f32> {
    let n = dims.nodes();
    let mut f = vec![0.0f32; Q * n];
    for i in 0..Q {
        f[i * n..(i + 1) * n].fill(value[i]);
    }
    f
}

/// Calls `visit(node index)` for every node of the outer layer.
pub fn for_each_boundary_node(dims: Dims, mut visit: impl FnMut(usize)) {
    for z in 0..dims.nz {
        for y in 0..dims.ny {
            if z == 0 || y == 0 || z + 1 == dims.nz || y + 1 == dims.ny {
                (0..dims.nx).for_each(|x| visit(dims.index(x, y, z)));
            } else {
                visit(dims.index(0, y, z));
                visit(dims.index(dims.nx - 1, y, z));
            }
        }
    }
}

/// What a ground's nodes hold at the start, per direction, under a fixed boundary with a
/// ground: what the ground reflects of the held downward values going up, those values going
/// down. A ground node sends up only what the ground reflects of what arrives: starting it at
/// an upward beam's held value would inject light that time stepping can take for converged
/// while it crosses the lattice.
pub fn ground_held(boundary: &Boundary) -> Option<[f32; Q]> {
    let (bc, a) = (boundary.values()?, boundary.ground()?);
    let flux = down_flux(|i| bc[i]);
    Some(std::array::from_fn(|i| match C[i][2] > 0 {
        true => ground_emission(a, flux, i),
        false => bc[i],
    }))
}

/// Visits every boundary node with the values it holds: the ground's reflection on a ground's
/// nodes ([`ground_held`]), the fixed values elsewhere (nothing for periodic).
pub fn for_each_held(dims: Dims, boundary: &Boundary, mut visit: impl FnMut(usize, &[f32; Q])) {
    let Some(bc) = boundary.values() else { return };
    let reflected = ground_held(boundary);
    for_each_boundary_node(dims, |k| {
        let [x, y, z] = dims.coords(k);
        match &reflected {
            Some(r) if boundary.is_ground_node(dims, x, y, z) => visit(k, r),
            _ => visit(k, bc),
        }
    });
}

/// Overwrites boundary nodes of `f` with the fixed values (no-op for periodic).
pub fn impose_boundary(dims: Dims, boundary: &Boundary, f: &mut [f32]) {
    let n = dims.nodes();
    for_each_held(dims, boundary, |k, v| {
        for i in 0..Q {
            f[i * n + k] = v[i];
        }
    });
}

/// Density field with boundary nodes cleared: under a fixed boundary they are sources, not
/// matter, in the kernel and the reference alike.
pub fn effective_density(dims: Dims, boundary: &Boundary, nu: Vec<f32>) -> Vec<f32> {
    let mut out = nu;
    if boundary.values().is_some() {
        for_each_boundary_node(dims, |k| out[k] = 0.0);
    }
    out
}
