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
