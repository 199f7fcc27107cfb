//! Coarse density from the instances: each model's fine lattice becomes points carrying leaf
//! area, moved through each instance's transform and splatted trilinearly onto the world grid,
//! so leaf area is conserved exactly. A coarse node holding area A gets
//! `nu = 1 - exp(-G A / cell^2)`, the same rule as the fine lattice (voxels::voxelize).

use glam::{DMat4, DVec3};

use super::{Region, WorldGrid};
use crate::bake::BakeInput;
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

/// Density per node from leaf area per node.
pub fn to_density(area: &[f64], cell: f64) -> Vec<f32> {
    area.iter().map(|&a| leaf_density(a, cell) as f32).collect()
}
