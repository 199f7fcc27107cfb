//! Voxelisation: where a model sits on its own lattice, and the leaf and wood area each cell
//! holds, by exact clipping (voxels/clip.rs).
//!
//! Frame: N nodes on the longest edge of the model's bounds, `pad` empty nodes on every side;
//! lattice nodes sit at integer lattice coordinates and node k's cell spans [k - 1/2, k + 1/2).

use glam::{DMat4, DVec3};
use rayon::prelude::*;

use super::clip::{clip_triangle, CellGrid};
use super::mesh::Mesh;
use crate::error::{Error, Result};
use crate::lattice::grid::Dims;

/// A model's lattice: its dimensions, node spacing and placement in model space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeFrame {
    pub dims: Dims,
    /// Node spacing (cell edge) in model units.
    pub lambda: f64,
    /// Model-space position of node (0, 0, 0).
    pub node0: DVec3,
}

impl LatticeFrame {
    /// Fits `bounds` with `n` nodes on the longest edge, `pad` of them empty on each side, the
    /// model centred on every axis.
    pub fn fit(bounds: (DVec3, DVec3), n: usize, pad: usize) -> Result<Self> {
        let (lo, hi) = bounds;
        let extent = hi - lo;
        let longest = extent.max_element();
        if !(longest > 0.0 && longest.is_finite()) {
            return Err(Error::invalid(
                "model bounds",
                format!("{lo} .. {hi}"),
                "the model has no extent",
            ));
        }
        if n < 2 * pad + 1 {
            return Err(Error::invalid(
                "lattice size",
                n,
                &format!("needs more than 2 x {pad} padding nodes"),
            ));
        }
        // Interior cells span the longest edge exactly.
        let lambda = longest / (n - 2 * pad) as f64;
        let count = |e: f64| ((e / lambda).ceil() as usize).max(1) + 2 * pad;
        let dims = Dims::new(
            count(extent.x).min(n),
            count(extent.y).min(n),
            count(extent.z).min(n),
        )?;
        let centre = (lo + hi) * 0.5;
        let span = DVec3::new(
            dims.nx as f64 - 1.0,
            dims.ny as f64 - 1.0,
            dims.nz as f64 - 1.0,
        ) * lambda;
        Ok(LatticeFrame {
            dims,
            lambda,
            node0: centre - span * 0.5,
        })
    }

    /// As [`fit`](Self::fit), over a ground at model z = 0: the bottom layer of nodes lies
    /// half a cell below it, so the ground's surface is the floor of the first interior cell
    /// and the bottom face can reflect (lattice::grid::Boundary::Ground). Anything below the
    /// ground is outside the lattice.
    pub fn fit_on_ground(bounds: (DVec3, DVec3), n: usize, pad: usize) -> Result<Self> {
        let (mut lo, hi) = bounds;
        // A flat model lying on the ground (hi.z = 0) sits in the first interior cell.
        if hi.z.is_nan() || hi.z < 0.0 {
            return Err(Error::invalid(
                "model bounds",
                format!("{lo} .. {hi}"),
                "the model lies wholly below the ground (z = 0): check its up axis",
            ));
        }
        lo.z = 0.0;
        let mut f = Self::fit((lo, hi), n, pad)?;
        let nz = ((hi.z / f.lambda).ceil() as usize).max(1) + 1 + pad;
        f.dims = Dims::new(f.dims.nx, f.dims.ny, nz.min(n))?;
        f.node0.z = -0.5 * f.lambda;
        Ok(f)
    }

    /// Model space to lattice coordinates (node centres at integers): stored with the bake.
    pub fn model_to_lattice(&self) -> DMat4 {
        DMat4::from_scale(DVec3::splat(1.0 / self.lambda)) * DMat4::from_translation(-self.node0)
    }

    fn cells(&self) -> CellGrid {
        CellGrid {
            origin: self.node0 - DVec3::splat(0.5 * self.lambda),
            lambda: self.lambda,
            dims: self.dims.as_array(),
        }
    }
}

/// Leaf and wood area per cell (compact lattice layout), model units squared.
#[derive(Clone, Debug)]
pub struct CellAreas {
    pub leaf: Vec<f64>,
    pub wood: Vec<f64>,
    /// Area that fell outside the lattice (zero when the frame was fitted to the model).
    pub outside: f64,
}

/// Clips every triangle of `mesh` to the cells of `frame`, in parallel over triangles. Each
/// thread accumulates into its own lattice-sized arrays, so the triangles are split into only a
/// few chunks per thread (every accumulator costs a full lattice to zero and to add).
pub fn cell_areas(mesh: &Mesh, frame: &LatticeFrame) -> CellAreas {
    let grid = frame.cells();
    let n = frame.dims.nodes();
    let tris = mesh.triangles.len();
    let chunk = tris.div_ceil(2 * rayon::current_num_threads()).max(1);
    let empty = || CellAreas {
        leaf: vec![0.0; n],
        wood: vec![0.0; n],
        outside: 0.0,
    };
    (0..tris.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let mut acc = empty();
            for t in c * chunk..((c + 1) * chunk).min(tris) {
                let w = mesh.opacity[t];
                let target = if mesh.leaf[t] {
                    &mut acc.leaf
                } else {
                    &mut acc.wood
                };
                acc.outside +=
                    w * clip_triangle(&grid, mesh.triangle(t), |k, a| target[k] += w * a);
            }
            acc
        })
        .reduce(empty, |mut a, b| {
            a.leaf.iter_mut().zip(&b.leaf).for_each(|(x, y)| *x += y);
            a.wood.iter_mut().zip(&b.wood).for_each(|(x, y)| *x += y);
            a.outside += b.outside;
            a
        })
}

/// Leaf projection factor for randomly oriented leaves: a flat leaf of one-sided area A
/// shadows A/2 on average.
pub const G_FACTOR: f64 = 0.5;

/// Density of a cell holding one-sided leaf area `area` (model units squared) at spacing
/// `lambda`: the chance that a step through the cell meets a leaf, `1 - exp(-G A / lambda^2)`.
pub fn leaf_density(area: f64, lambda: f64) -> f64 {
    1.0 - (-G_FACTOR * area / (lambda * lambda)).exp()
}

/// Leaf-equivalent area of wood surface `s`: a convex opaque body (a branch) of surface S
/// shadows S/4 on average (Cauchy's formula), as much as a leaf of one-sided area S/2.
pub fn wood_as_leaf_area(s: f64) -> f64 {
    0.5 * s
}

/// A model on its lattice: what a bake needs and what `forestcl voxelize` writes.
#[derive(Clone, Debug)]
pub struct Voxels {
    pub frame: LatticeFrame,
    /// Density per node (compact layout): [`leaf_density`] of the leaf area plus the wood's
    /// leaf-equivalent area.
    pub nu: Vec<f32>,
    /// Per node, the share of interactions that meet wood (its part of the leaf-equivalent
    /// area); None when the model has no wood inside the lattice.
    pub wood_share: Option<Vec<f32>>,
    pub leaf_area: f64,
    pub wood_area: f64,
    /// Seconds spent clipping.
    pub clip_seconds: f64,
}

/// Voxelises `mesh` with `n` nodes on its longest edge and one empty node of padding.
pub fn voxelize(mesh: &Mesh, n: usize) -> Result<Voxels> {
    voxelize_in(mesh, n, false)
}

/// [`voxelize`]; `ground`: in the frame over a ground at z = 0 ([`LatticeFrame::fit_on_ground`]).
pub fn voxelize_in(mesh: &Mesh, n: usize, ground: bool) -> Result<Voxels> {
    let bounds = mesh.bounds().ok_or_else(|| Error::Unsupported {
        detail: "the model has no triangles: nothing to voxelise".into(),
    })?;
    let frame = match ground {
        true => LatticeFrame::fit_on_ground(bounds, n, 1)?,
        false => LatticeFrame::fit(bounds, n, 1)?,
    };
    let d = frame.dims;
    // Leaf and wood areas (f64), then density and wood share (f32), per node.
    crate::budget::check(
        &format!("a lattice of {}x{}x{} nodes", d.nx, d.ny, d.nz),
        24.0 * d.nodes() as f64,
        "use fewer nodes ([bake] size or model.lattice, voxelize --size)",
    )?;
    let t = std::time::Instant::now();
    let cells = cell_areas(mesh, &frame);
    let clip_seconds = t.elapsed().as_secs_f64();
    let (nu, share): (Vec<f32>, Vec<f32>) = cells
        .leaf
        .par_iter()
        .zip(&cells.wood)
        .map(|(&l, &w)| {
            let w = wood_as_leaf_area(w);
            let share = if l + w > 0.0 { w / (l + w) } else { 0.0 };
            (leaf_density(l + w, frame.lambda) as f32, share as f32)
        })
        .unzip();
    let wood_area: f64 = cells.wood.iter().sum();
    Ok(Voxels {
        frame,
        nu,
        wood_share: (wood_area > 0.0).then_some(share),
        leaf_area: cells.leaf.iter().sum(),
        wood_area,
        clip_seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A little "plant": random leaf quads in a box, and a wood column.
    fn plant() -> Mesh {
        let mut m = Mesh::default();
        let mut s = crate::random::SplitMix64(99);
        let mut rnd = || s.uniform();
        for _ in 0..300 {
            let c = DVec3::new(rnd() * 4.0 - 2.0, rnd() * 4.0 - 2.0, 2.0 + rnd() * 3.0);
            let (u, v) = (
                DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.4,
                DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.4,
            );
            let b = m.positions.len() as u32;
            m.positions.extend([c, c + u, c + u + v, c + v]);
            m.triangles.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
            m.leaf.extend([true, true]);
            m.opacity.extend([0.5, 0.5]);
        }
        let b = m.positions.len() as u32;
        m.positions.extend([
            DVec3::new(-0.1, 0.0, 0.0),
            DVec3::new(0.1, 0.0, 0.0),
            DVec3::new(0.1, 0.0, 3.0),
            DVec3::new(-0.1, 0.0, 3.0),
        ]);
        m.triangles.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
        m.leaf.extend([false, false]);
        m.opacity.extend([1.0, 1.0]);
        m
    }

    #[test]
    fn clipped_leaf_area_sums_to_the_model_leaf_area() {
        let m = plant();
        let f = LatticeFrame::fit(m.bounds().unwrap(), 48, 1).unwrap();
        let a = cell_areas(&m, &f);
        let total: f64 = a.leaf.iter().sum();
        assert!(
            (total / m.leaf_area() - 1.0).abs() < 1e-4,
            "{total} vs {}",
            m.leaf_area()
        );
        assert!(a.outside < 1e-12);
        assert!((a.wood.iter().sum::<f64>() - 0.6).abs() < 1e-9);
        // Padding: nothing on the outer layer.
        for (k, v) in a.leaf.iter().enumerate() {
            let [x, y, z] = f.dims.coords(k);
            if f.dims.is_boundary(x, y, z) {
                assert_eq!(*v, 0.0);
            }
        }
    }

    #[test]
    fn frame_over_a_ground_puts_the_floor_of_the_first_cell_at_z_0() {
        let f = LatticeFrame::fit_on_ground(
            (DVec3::new(-2.0, -1.0, -0.5), DVec3::new(2.0, 1.0, 8.0)),
            34,
            1,
        )
        .unwrap();
        let m = f.model_to_lattice();
        // Cell k spans lattice [k - 1/2, k + 1/2): z = 0 is the floor of cell 1.
        assert!((m.transform_point3(DVec3::ZERO).z - 0.5).abs() < 1e-12);
        assert_eq!(f.dims.nz, 34);
        // A flat model on the ground is kept; one wholly below it is refused.
        let flat = (DVec3::new(0.0, 0.0, 0.0), DVec3::new(2.0, 1.0, 0.0));
        assert!(LatticeFrame::fit_on_ground(flat, 16, 1).is_ok());
        let below = (DVec3::new(0.0, 0.0, -3.0), DVec3::new(2.0, 1.0, -1.0));
        let e = LatticeFrame::fit_on_ground(below, 16, 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("below the ground"), "{e}");
    }

    #[test]
    fn frame_maps_bounds_inside_the_padding() {
        let f = LatticeFrame::fit(
            (DVec3::new(-2.0, -1.0, 0.0), DVec3::new(2.0, 1.0, 8.0)),
            34,
            1,
        )
        .unwrap();
        assert_eq!(f.dims.nz, 34);
        let m = f.model_to_lattice();
        let top = m.transform_point3(DVec3::new(0.0, 0.0, 8.0));
        let bottom = m.transform_point3(DVec3::new(0.0, 0.0, 0.0));
        assert!(
            (bottom.z - 0.5).abs() < 1e-12 && (top.z - 32.5).abs() < 1e-12,
            "{bottom} {top}"
        );
    }

    #[test]
    fn a_rotated_model_voxelises_to_the_rotated_field() {
        let m = plant();
        // Rotating 90 degrees about z maps (x, y) to (-y, x); make the bounds square first.
        let (lo, hi) = m.bounds().unwrap();
        let c = (lo + hi) * 0.5;
        let r = (hi - lo).x.max((hi - lo).y) * 0.5;
        let sq = m;
        let bounds = |m: &Mesh| {
            let (l, h) = m.bounds().unwrap();
            (
                l.min(c + DVec3::new(-r, -r, lo.z - c.z)),
                h.max(c + DVec3::new(r, r, hi.z - c.z)),
            )
        };
        let rot = sq.transformed(|p| {
            let d = p - c;
            c + DVec3::new(-d.y, d.x, d.z)
        });
        let (fa, fb) = (
            LatticeFrame::fit(bounds(&sq), 40, 1).unwrap(),
            LatticeFrame::fit(bounds(&rot), 40, 1).unwrap(),
        );
        assert_eq!(fa.dims, fb.dims);
        let (a, b) = (cell_areas(&sq, &fa), cell_areas(&rot, &fb));
        let d = fa.dims;
        let mut worst = 0.0f64;
        for z in 0..d.nz {
            for y in 0..d.ny {
                for x in 0..d.nx {
                    // Node (x, y) goes to (nx - 1 - y, x) under the rotation.
                    let (u, v) = (d.nx - 1 - y, x);
                    worst = worst.max((a.leaf[d.index(x, y, z)] - b.leaf[d.index(u, v, z)]).abs());
                }
            }
        }
        assert!(worst < 1e-9, "rotated field differs by {worst}");
    }

    #[test]
    fn density_rule_limits() {
        assert_eq!(leaf_density(0.0, 0.1), 0.0);
        assert!(leaf_density(1e9, 0.1) <= 1.0);
        assert!((leaf_density(0.02, 0.1) - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
    }
}
