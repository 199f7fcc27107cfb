//! The global grid on the device: the forest's coarse solutions and each instance's own (in
//! TLAS order, as the shading kernel indexes them) in one payload, and the frame's world-space
//! blend of coarse base solutions for the sun.

use glam::DVec3;

use super::layout::RtCoarse;
use crate::accel::Accel;
use crate::bake::Bake;
use crate::error::Result;
use crate::global::GlobalGrid;
use crate::lattice::basis::select;
use crate::lattice::d3q19::is_axial;

fn entry(b: &Bake, offset: usize) -> RtCoarse {
    let m = glam::Mat4::from_cols_array(&b.header.model_to_lattice);
    let row = |i: usize| m.row(i).to_array();
    let d = b.header.dims;
    RtCoarse {
        w2l: [row(0), row(1), row(2)],
        dims: [
            d[0] as u32,
            d[1] as u32,
            d[2] as u32,
            b.header.nodes() as u32,
        ],
        offset: offset as u32,
        _pad: [0; 3],
    }
}

/// Table (forest first, then one window per instance in TLAS order) and payload.
pub fn coarse_buffers(g: &GlobalGrid, accel: &Accel) -> (Vec<RtCoarse>, Vec<f32>) {
    let mut payload = g.world.payload.clone();
    let mut table = vec![entry(&g.world, 0)];
    for inst in &accel.instances {
        let (_, b) = &g.alone[inst.id as usize];
        table.push(entry(b, payload.len()));
        payload.extend_from_slice(&b.payload);
    }
    (table, payload)
}

/// Slots and weights of the coarse solutions for photons travelling along `-to_sun` (world
/// frame), then B_0 (weight 1). Every coarse bake holds all 19 solutions in order.
pub fn coarse_blend(to_sun: DVec3, sun_up: bool) -> Result<([i32; 4], [f32; 4])> {
    let mut slot = [-1, -1, -1, 0];
    let mut w = [0.0, 0.0, 0.0, 1.0];
    if sun_up {
        let b = select((-to_sun).to_array())?;
        for k in 0..3 {
            let j = b.indices[k];
            slot[k] = j as i32;
            w[k] = (b.weights[k]
                / if is_axial(j) {
                    1.0
                } else {
                    std::f64::consts::SQRT_2
                }) as f32;
        }
    }
    Ok((slot, w))
}
