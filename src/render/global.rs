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

fn entry(b: &Bake, w2l: glam::Mat4, offset: usize) -> RtCoarse {
    let row = |i: usize| w2l.row(i).to_array();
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
        ground: b
            .header
            .ground
            .as_ref()
            .and_then(|g| g.first())
            .map_or(-1.0, |&a| crate::bake::lattice_ground_albedo(a) as f32),
        _pad: [0; 2],
    }
}

/// Table (forest first, then one entry per instance in TLAS order, each with its own map into
/// the window it reads) and payload (the forest, then each window read, once), holding of each
/// coarse bake only the solutions in `keep` (ascending), so the kernels' slot k is solution
/// keep[k].
pub fn coarse_buffers(
    g: &GlobalGrid,
    accel: &Accel,
    keep: &[usize],
) -> Result<(Vec<RtCoarse>, Vec<f32>)> {
    let mut payload = Vec::new();
    let mut table = Vec::with_capacity(accel.instances.len() + 1);
    let put = |b: &Bake, payload: &mut Vec<f32>| -> Result<usize> {
        let at = payload.len();
        for &j in keep {
            let field = b
                .field(j, 0)
                .ok_or_else(|| crate::error::Error::Unsupported {
                    detail: format!(
                        "coarse bake {} lacks solution {j} (it was solved for other suns)",
                        b.header.model
                    ),
                })?;
            payload.extend_from_slice(field);
        }
        Ok(at)
    };
    let w = &g.world;
    let at = put(w, &mut payload)?;
    table.push(entry(
        w,
        glam::Mat4::from_cols_array(&w.header.model_to_lattice),
        at,
    ));
    let mut placed: Vec<Option<usize>> = vec![None; g.windows.len()];
    for i in &accel.instances {
        let (k, w2l) = g.alone[i.id as usize];
        let b = &g.windows[k].1;
        let at = match placed[k] {
            Some(at) => at,
            None => *placed[k].insert(put(b, &mut payload)?),
        };
        table.push(entry(b, w2l.as_mat4(), at));
    }
    Ok((table, payload))
}

/// The kernels' slots of coarse solutions `slot` (solution ids; -1: none) when the device holds
/// `keep`; an error names a solution the frame needs that was not uploaded.
pub fn uploaded_slots(slot: [i32; 4], keep: &[usize]) -> Result<[i32; 4]> {
    let mut out = [-1; 4];
    for (o, &j) in out.iter_mut().zip(&slot) {
        if j >= 0 {
            let k = keep.iter().position(|&x| x == j as usize).ok_or_else(|| {
                crate::error::Error::Unsupported {
                    detail: format!(
                        "the global grid's coarse solution {j} is not on the device (uploaded: {keep:?}): \
                         prepare the scene for this sun"
                    ),
                }
            })?;
            *o = k as i32;
        }
    }
    Ok(out)
}

/// Solution ids (the kernels' slots come from [`uploaded_slots`]) and weights of the coarse
/// solutions for photons travelling along `-to_sun` (world frame), then B_0 (weight 1).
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_follow_the_uploaded_solutions_and_a_missing_one_is_refused() {
        let keep = [0, 3, 7, 12];
        assert_eq!(uploaded_slots([7, 12, 3, 0], &keep).unwrap(), [2, 3, 1, 0]);
        assert_eq!(
            uploaded_slots([-1, -1, -1, 0], &keep).unwrap(),
            [-1, -1, -1, 0]
        );
        let e = uploaded_slots([5, 3, 7, 0], &keep).unwrap_err().to_string();
        assert!(e.contains("coarse solution 5"), "{e}");
    }
}
