//! Coarse density from the instances: each model's fine lattice becomes points carrying leaf
//! area, moved through each instance's transform and splatted trilinearly onto the world grid,
//! so leaf area is conserved exactly. A coarse node holding area A gets
//! `nu = 1 - exp(-G A / cell^2)`, the same rule as the fine lattice (voxels::voxelize).
//! Processes laying out one grid (MPI ranks) split the instances' splats ([`Shares`]).

use glam::{DMat4, DVec3};
use rayon::prelude::*;

use super::{Region, WorldGrid};
use crate::bake::BakeInput;
use crate::error::Result;
use crate::scene::Scene;
use crate::voxels::voxelize::{leaf_density, G_FACTOR};

/// A model's leaf area as points in model space (one per fine node holding matter).
pub struct LeafPoints {
    pub pos: Vec<DVec3>,
    /// Leaf-equivalent one-sided area, model units squared.
    pub area: Vec<f64>,
}

/// Inverts the fine rule: a node of density nu at spacing lambda holds -ln(1 - nu) lambda^2 / G.
pub fn leaf_points(input: &BakeInput) -> LeafPoints {
    let m2l = input.model_to_lattice.as_dmat4();
    let l2m = m2l.inverse();
    let lambda = 1.0 / m2l.x_axis.x;
    let d = input.dims;
    let (mut pos, mut area) = (Vec::new(), Vec::new());
    for (k, &nu) in input.nu.iter().enumerate() {
        if nu > 0.0 {
            let [x, y, z] = d.coords(k);
            pos.push(l2m.transform_point3(DVec3::new(x as f64, y as f64, z as f64)));
            let nu = (nu as f64).min(1.0 - 1e-7);
            area.push(-(1.0 - nu).ln() * lambda * lambda / G_FACTOR);
        }
    }
    LeafPoints { pos, area }
}

impl LeafPoints {
    /// The points merged into cubes of `spacing` model units, each cube's area at its
    /// area-weighted centre: total area and first moments are kept, so a splat onto cells
    /// several cubes wide moves by second-order terms only, while a forest of 100,000
    /// instances splats some 50 times fewer points (docs/global.md, "Merged leaf points").
    pub fn merged(&self, spacing: f64) -> LeafPoints {
        if self.pos.is_empty() || !(spacing > 0.0 && spacing.is_finite()) {
            return LeafPoints {
                pos: self.pos.clone(),
                area: self.area.clone(),
            };
        }
        let key = |p: DVec3| {
            let q = (p / spacing).floor();
            (q.x as i64, q.y as i64, q.z as i64)
        };
        let mut cubes: std::collections::BTreeMap<(i64, i64, i64), (DVec3, f64)> =
            Default::default();
        for (p, &a) in self.pos.iter().zip(&self.area) {
            let c = cubes.entry(key(*p)).or_insert((DVec3::ZERO, 0.0));
            c.0 += *p * a;
            c.1 += a;
        }
        let (mut pos, mut area) = (Vec::with_capacity(cubes.len()), Vec::new());
        for (_, (m, a)) in cubes {
            if a > 0.0 {
                pos.push(m / a);
                area.push(a);
            }
        }
        LeafPoints { pos, area }
    }
}

/// Adds the points of one instance (model to world `to_world`, uniform `scale`) to `acc`, the
/// leaf area per node of `region` of `grid`.
pub fn deposit(
    grid: &WorldGrid,
    region: &Region,
    points: &LeafPoints,
    to_world: DMat4,
    scale: f64,
    acc: &mut [f64],
) {
    let w2l = grid.world_to_lattice();
    let s2 = scale * scale;
    let rd = region.dims;
    for (p, &a) in points.pos.iter().zip(&points.area) {
        let q = w2l.transform_point3(to_world.transform_point3(*p))
            - DVec3::new(
                region.offset[0] as f64,
                region.offset[1] as f64,
                region.offset[2] as f64,
            );
        let f = q.floor();
        let t = q - f;
        for c in 0..8 {
            let (dx, dy, dz) = ((c & 1) as i64, ((c >> 1) & 1) as i64, ((c >> 2) & 1) as i64);
            let (x, y, z) = (f.x as i64 + dx, f.y as i64 + dy, f.z as i64 + dz);
            if x < 0
                || y < 0
                || z < 0
                || x >= rd.nx as i64
                || y >= rd.ny as i64
                || z >= rd.nz as i64
            {
                continue;
            }
            let w = (if dx == 1 { t.x } else { 1.0 - t.x })
                * (if dy == 1 { t.y } else { 1.0 - t.y })
                * (if dz == 1 { t.z } else { 1.0 - t.z });
            acc[rd.index(x as usize, y as usize, z as usize)] += w * a * s2;
        }
    }
}

/// How the instances' splats are shared among the processes laying out one grid: process r of
/// N splats instances r, r + N, ..., and [`Shares::all`] hands everyone's to everyone, so all
/// end with the same layout, each splat computed once.
pub trait Shares {
    /// This process's index among them, and their number.
    fn part(&self) -> (usize, usize);
    /// Every process's bytes, in process order, from this one's.
    fn all(&mut self, mine: Vec<u8>) -> Vec<Vec<u8>>;
}

/// One process: it splats every instance.
pub struct Alone;

impl Shares for Alone {
    fn part(&self) -> (usize, usize) {
        (0, 1)
    }
    fn all(&mut self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        vec![mine]
    }
}

/// Each instance's leaf area on its own window: this process's share splatted here (in
/// parallel), the others' received; a splat is the same wherever it is computed.
pub(super) fn deposits(
    scene: &Scene,
    grid: &WorldGrid,
    points: &[LeafPoints],
    shares: &mut dyn Shares,
) -> Result<Vec<(Region, Vec<f64>)>> {
    let regions: Vec<Region> = scene
        .instances
        .iter()
        .map(|i| grid.window(scene.instance_bounds(i)))
        .collect::<Result<_>>()?;
    let (rank, parts) = shares.part();
    let mine: Vec<(usize, Vec<f64>)> = (rank..regions.len())
        .step_by(parts)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|k| {
            let i = &scene.instances[k];
            let mut a = vec![0.0f64; regions[k].dims.nodes()];
            deposit(
                grid,
                &regions[k],
                &points[i.model],
                i.to_world(),
                i.scale,
                &mut a,
            );
            (k, a)
        })
        .collect();
    let mut areas: Vec<Option<Vec<f64>>> = vec![None; regions.len()];
    if parts > 1 {
        // Each as (instance, values): every process knows the window's size.
        let mut bytes = Vec::new();
        for (k, a) in &mine {
            bytes.extend_from_slice(&(*k as u64).to_le_bytes());
            bytes.extend_from_slice(bytemuck::cast_slice(a));
        }
        for (_, other) in shares
            .all(bytes)
            .iter()
            .enumerate()
            .filter(|(r, _)| *r != rank)
        {
            let mut at = 0;
            while at < other.len() {
                let k = u64::from_le_bytes(other[at..at + 8].try_into().unwrap()) as usize;
                let n = regions[k].dims.nodes();
                let a = other[at + 8..at + 8 + 8 * n]
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                    .collect();
                areas[k] = Some(a);
                at += 8 + 8 * n;
            }
        }
    }
    for (k, a) in mine {
        areas[k] = Some(a);
    }
    Ok(regions
        .into_iter()
        .zip(areas)
        .map(|(r, a)| (r, a.expect("every instance splatted by some process")))
        .collect())
}

/// Density per node from leaf area per node.
pub fn to_density(area: &[f64], cell: f64) -> Vec<f32> {
    area.iter().map(|&a| leaf_density(a, cell) as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cloud of points (a crown of about 2 m) with areas.
    fn cloud() -> LeafPoints {
        let mut g = crate::random::SplitMix64(7);
        let (mut pos, mut area) = (Vec::new(), Vec::new());
        for _ in 0..20_000 {
            pos.push(DVec3::new(g.uniform(), g.uniform(), g.uniform()) * 2.0 + DVec3::Z);
            area.push(1e-3 * (0.5 + g.uniform()));
        }
        LeafPoints { pos, area }
    }

    #[test]
    fn merged_points_keep_area_and_centre_and_splat_close_to_the_fine_ones() {
        let fine = cloud();
        let merged = fine.merged(0.5);
        assert!(
            merged.pos.len() <= 64 + 27 && merged.pos.len() >= 8,
            "{}",
            merged.pos.len()
        );
        let moments = |p: &LeafPoints| {
            let a: f64 = p.area.iter().sum();
            let m: DVec3 = p.pos.iter().zip(&p.area).map(|(x, w)| *x * *w).sum();
            (a, m / a)
        };
        let ((a0, c0), (a1, c1)) = (moments(&fine), moments(&merged));
        assert!((a1 / a0 - 1.0).abs() < 1e-12 && (c1 - c0).length() < 1e-9);
        // Cells 8 cubes wide, as the grid merges them: each node's area within 0.3 % of the
        // fine splat's where it holds a tenth of the largest node's area or more (under 0.1 %
        // measured).
        let grid = WorldGrid::fit((DVec3::ZERO, DVec3::splat(4.0)), 4.0).unwrap();
        let to_world =
            DMat4::from_rotation_z(0.3) * DMat4::from_translation(DVec3::new(0.7, 0.2, 0.0));
        let splat = |p: &LeafPoints| {
            let mut acc = vec![0.0; grid.dims.nodes()];
            deposit(&grid, &grid.whole(), p, to_world, 1.0, &mut acc);
            acc
        };
        let (f, m) = (splat(&fine), splat(&merged));
        let top = f.iter().cloned().fold(0.0, f64::max);
        for (a, b) in f.iter().zip(&m) {
            if *a > 0.1 * top {
                assert!((b / a - 1.0).abs() < 0.003, "fine {a}, merged {b}");
            }
        }
        let sum = |v: &[f64]| v.iter().sum::<f64>();
        assert!((sum(&m) / sum(&f) - 1.0).abs() < 1e-9);
        // A spacing that is not positive merges nothing.
        assert_eq!(fine.merged(0.0).pos.len(), fine.pos.len());
    }
}
