//! Which plant's lattice lies over a point of the ground: a uniform 2D grid over the world's
//! x-y plane whose cells list the instances (TLAS order) whose lattice footprint overlaps
//! them. Shading looks a ground hit up here and lights it from that plant's bake (the
//! skylight its crown leaves, the light it scatters down), instead of from the open sky.

use crate::accel::layout::RtInstance;
use crate::accel::reference::apply;
use crate::error::{Error, Result};

use super::layout::RtBake;

/// Most cells the map may have per instance listed (it stays a small share of the scene).
const CELLS_PER_INSTANCE: usize = 4;

/// The map: cell (i, j) covers [x0 + i / inv_cell, x0 + (i + 1) / inv_cell) and likewise in y;
/// its instances are `items[cells[c]..cells[c + 1]]`, c = i + nx j.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroundMap {
    pub origin: [f32; 2],
    pub inv_cell: f32,
    pub dims: [u32; 2],
    pub cells: Vec<u32>,
    pub items: Vec<u32>,
}

/// The world x-y box of instance `inst`'s lattice over its own ground (model z = 0): None
/// when its model has no bake with a ground, or the instance does not stand on the world's
/// ground (tilted, or raised off z = 0), since its bake's ground is then not the world's.
pub fn footprint(inst: &RtInstance, bake: &RtBake) -> Option<([f32; 2], [f32; 2])> {
    if bake.dims[0] < 3 || bake.ground[0] < 0.0 {
        return None;
    }
    // The model's z axis must stay the world's (yaw, scale and shifts only) and its base at 0.
    let m = &inst.object_to_world;
    let tilt = m[0][2].abs() + m[1][2].abs() + (m[2][0].abs() + m[2][1].abs());
    if tilt > 1e-4 * m[2][2].abs() || m[2][2] <= 0.0 || m[2][3].abs() > 1e-3 {
        return None;
    }
    // Lattice to model: invert the affine m2l (rows of a 3 x 4 matrix).
    let l2m = glam::Affine3A::from_mat4(glam::Mat4::from_cols_array_2d(&[
        [bake.m2l[0][0], bake.m2l[1][0], bake.m2l[2][0], 0.0],
        [bake.m2l[0][1], bake.m2l[1][1], bake.m2l[2][1], 0.0],
        [bake.m2l[0][2], bake.m2l[1][2], bake.m2l[2][2], 0.0],
        [bake.m2l[0][3], bake.m2l[1][3], bake.m2l[2][3], 1.0],
    ]))
    .inverse();
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    // The interior nodes' x-y extent, at the ground's height (lattice z = 0.5).
    for c in 0..4 {
        let q = glam::Vec3::new(
            if c & 1 == 0 {
                1.0
            } else {
                (bake.dims[0] - 2) as f32
            },
            if c & 2 == 0 {
                1.0
            } else {
                (bake.dims[1] - 2) as f32
            },
            0.5,
        );
        let w = apply(&inst.object_to_world, l2m.transform_point3a(q.into()), 1.0);
        for k in 0..2 {
            lo[k] = lo[k].min(w[k]);
            hi[k] = hi[k].max(w[k]);
        }
    }
    (lo.iter().chain(&hi).all(|v| v.is_finite()) && lo[0] < hi[0] && lo[1] < hi[1])
        .then_some((lo, hi))
}

impl GroundMap {
    /// The map of `insts` (TLAS order) over their models' `bakes`; empty when no instance's
    /// lattice lies on the world's ground.
    pub fn build(insts: &[RtInstance], bakes: &[RtBake]) -> Result<Self> {
        let feet: Vec<(u32, [f32; 2], [f32; 2])> = insts
            .iter()
            .enumerate()
            .filter_map(|(k, i)| {
                let b = bakes.get(i.model as usize)?;
                footprint(i, b).map(|(lo, hi)| (k as u32, lo, hi))
            })
            .collect();
        if feet.is_empty() {
            return Ok(GroundMap::default());
        }
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        let mut sizes: Vec<f32> = Vec::with_capacity(feet.len());
        for (_, a, b) in &feet {
            for k in 0..2 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
            sizes.push((b[0] - a[0]).max(b[1] - a[1]));
        }
        sizes.sort_by(|a, b| a.total_cmp(b));
        // Cells of the median footprint's edge, coarsened until their count fits the budget.
        let mut cell = sizes[sizes.len() / 2].max(1e-3);
        let budget = CELLS_PER_INSTANCE * feet.len() + 16;
        let count = |c: f32| {
            let n = |k: usize| ((hi[k] - lo[k]) / c).ceil().max(1.0) as usize;
            (n(0), n(1))
        };
        while count(cell).0.saturating_mul(count(cell).1) > budget {
            cell *= 1.5;
        }
        let (nx, ny) = count(cell);
        let inv = 1.0 / cell;
        let range = |a: f32, b: f32, k: usize, n: usize| {
            let i0 = (((a - lo[k]) * inv).floor().max(0.0) as usize).min(n - 1);
            let i1 = (((b - lo[k]) * inv).floor().max(0.0) as usize).min(n - 1);
            i0..=i1
        };
        let mut per: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for (k, a, b) in &feet {
            for j in range(a[1], b[1], 1, ny) {
                for i in range(a[0], b[0], 0, nx) {
                    per[i + nx * j].push(*k);
                }
            }
        }
        let total: usize = per.iter().map(Vec::len).sum();
        if total > u32::MAX as usize / 2 {
            return Err(Error::invalid(
                "ground map",
                total.to_string(),
                "too many instance entries for 32-bit indices",
            ));
        }
        let mut cells = Vec::with_capacity(nx * ny + 1);
        let mut items = Vec::with_capacity(total);
        for p in per {
            cells.push(items.len() as u32);
            items.extend(p);
        }
        cells.push(items.len() as u32);
        Ok(GroundMap {
            origin: lo,
            inv_cell: inv,
            dims: [nx as u32, ny as u32],
            cells,
            items,
        })
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The map's place as the frame carries it (RtFrame::gmap: x0, y0, 1 / cell, 0;
    /// gmap_dims: nx, ny, 0, 0); None for an empty map.
    pub fn frame(&self) -> Option<([f32; 4], [u32; 4])> {
        (!self.is_empty()).then(|| {
            (
                [self.origin[0], self.origin[1], self.inv_cell, 0.0],
                [self.dims[0], self.dims[1], 0, 0],
            )
        })
    }

    /// The instances listed at world point (x, y), as the kernel finds them
    /// (kernels/shade.cl, rt_ground_cell): none outside the map.
    pub fn at(&self, x: f32, y: f32) -> &[u32] {
        if self.is_empty() {
            return &[];
        }
        let fx = (x - self.origin[0]) * self.inv_cell;
        let fy = (y - self.origin[1]) * self.inv_cell;
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.dims[0] as f32 && fy < self.dims[1] as f32) {
            return &[];
        }
        let c = fx as usize + self.dims[0] as usize * fy as usize;
        &self.items[self.cells[c] as usize..self.cells[c + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An instance at (x, y) turned by `yaw` radians about z, scaled by `s`.
    fn inst(x: f32, y: f32, yaw: f32, s: f32) -> RtInstance {
        let (c, n) = (yaw.cos() * s, yaw.sin() * s);
        RtInstance {
            object_to_world: [[c, -n, 0.0, x], [n, c, 0.0, y], [0.0, 0.0, s, 0.0]],
            ..Default::default()
        }
    }

    /// A bake over model x, y in [-2, 2], z in [0, 4], 9 nodes of 0.5 per axis: node centres at
    /// model -2 + 0.5 (k - 0.5)... as lattice/grid's fit: q = (p - lo) / cell + 0.5.
    fn bake() -> RtBake {
        RtBake {
            m2l: [
                [2.0, 0.0, 0.0, 4.5],
                [0.0, 2.0, 0.0, 4.5],
                [0.0, 0.0, 2.0, 0.5],
            ],
            dims: [10, 10, 10, 1000],
            ground: [0.2, 0.2, 0.2],
            ..Default::default()
        }
    }

    #[test]
    fn the_map_finds_exactly_the_instances_whose_footprint_holds_a_point() {
        let insts: Vec<RtInstance> = (0..40)
            .map(|k| {
                let k = k as f32;
                inst(
                    (k * 7.3) % 30.0,
                    (k * 3.1) % 20.0,
                    k * 0.4,
                    0.7 + (k % 3.0) * 0.2,
                )
            })
            .collect();
        let b = bake();
        let map = GroundMap::build(&insts, &[b]).unwrap();
        assert!(map.cells.len() - 1 <= CELLS_PER_INSTANCE * insts.len() + 16);
        let mut rng = crate::random::SplitMix64(5);
        let mut hits = 0;
        for _ in 0..4000 {
            let (x, y) = (
                rng.uniform() as f32 * 40.0 - 5.0,
                rng.uniform() as f32 * 30.0 - 5.0,
            );
            let listed = map.at(x, y);
            for (k, i) in insts.iter().enumerate() {
                let (lo, hi) = footprint(i, &b).unwrap();
                let inside = x >= lo[0] && x <= hi[0] && y >= lo[1] && y <= hi[1];
                // Every footprint holding the point is listed (the cell may list more).
                assert!(!inside || listed.contains(&(k as u32)), "({x}, {y}) in {k}");
                hits += inside as usize;
            }
        }
        assert!(hits > 500, "points inside footprints: {hits}");
    }

    #[test]
    fn a_footprint_is_the_lattice_interior_at_the_ground() {
        let (lo, hi) = footprint(&inst(10.0, -3.0, 0.0, 1.0), &bake()).unwrap();
        // Interior nodes 1..=8 lie at model (k - 4.5) / 2: -1.75 .. 1.75.
        assert!(
            (lo[0] - 8.25).abs() < 1e-5 && (hi[0] - 11.75).abs() < 1e-5,
            "{lo:?} {hi:?}"
        );
        assert!((lo[1] + 4.75).abs() < 1e-5 && (hi[1] + 1.25).abs() < 1e-5);
    }

    #[test]
    fn no_footprint_without_a_ground_or_off_the_world_ground() {
        let b = bake();
        let no_ground = RtBake {
            ground: [-1.0; 3],
            ..b
        };
        assert_eq!(footprint(&inst(0.0, 0.0, 0.3, 1.0), &no_ground), None);
        let mut raised = inst(0.0, 0.0, 0.3, 1.0);
        raised.object_to_world[2][3] = 2.0;
        assert_eq!(footprint(&raised, &b), None);
        let tilted = RtInstance {
            object_to_world: [
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 0.8, -0.6, 0.0],
                [0.0, 0.6, 0.8, 0.0],
            ],
            ..Default::default()
        };
        assert_eq!(footprint(&tilted, &b), None);
        assert!(GroundMap::build(&[tilted], &[b]).unwrap().is_empty());
        assert!(GroundMap::default().at(0.0, 0.0).is_empty());
    }
}
