//! The scale factors S on the host: a plain-Rust twin of the shading kernel's
//! `rt_coarse_sample` (through the bakes' trilinear reference, compress::blocks::sample_plain)
//! and `rt_global_scale` (kernels/shade.cl), and each instance's mean S over its leaf area, the
//! figure by which shared windows are measured against exact ones.

use glam::{DMat4, DVec3};

use super::density::LeafPoints;
use super::{GlobalGrid, SCALE_EPS_SKY, SCALE_EPS_SUN, SCALE_MAX};
use crate::bake::Bake;
use crate::compress::blocks::sample_plain;
use crate::lattice::grid::Dims;
use crate::scene::Scene;

/// Trilinear sample of solution `j` of `b` at world point `p` (world to lattice `w2l`),
/// clamped to the lattice as the kernel clamps; None if `b` lacks `j`.
pub fn sample(b: &Bake, j: usize, w2l: &DMat4, p: DVec3) -> Option<f64> {
    let [nx, ny, nz] = b.header.dims;
    let d = Dims::new(nx, ny, nz).ok()?;
    let mut q = w2l.transform_point3(p).as_vec3().to_array();
    // As the kernel: over a ground the bottom layer is not light at a point (bake::ground).
    if b.header.ground.is_some() {
        q[2] = q[2].max(1.0);
    }
    Some(sample_plain(b.field(j, 0)?, d, q) as f64)
}

/// The sun blend (solution ids `slot`, -1 for none, and weights `w`, as
/// render::global::coarse_blend gives them) and B_0 of `b` at `p`.
fn light(b: &Bake, w2l: &DMat4, slot: &[i32; 4], w: &[f32; 4], p: DVec3) -> Option<(f64, f64)> {
    let mut sun = 0.0;
    for k in 0..3 {
        if w[k] != 0.0 && slot[k] >= 0 {
            sun += w[k] as f64 * sample(b, slot[k] as usize, w2l, p)?;
        }
    }
    let sky = if slot[3] >= 0 {
        sample(b, slot[3] as usize, w2l, p)?
    } else {
        0.0
    };
    Some((sun, sky))
}

/// (S_sun, S_sky) of scene instance `k` at world point `p`.
pub fn scale(
    g: &GlobalGrid,
    k: usize,
    slot: &[i32; 4],
    w: &[f32; 4],
    p: DVec3,
) -> Option<[f64; 2]> {
    let forest = DMat4::from_cols_array(&g.world.header.model_to_lattice.map(|x| x as f64));
    let (fs, fa) = light(&g.world, &forest, slot, w, p)?;
    let (win, w2l) = &g.alone[k];
    let (as_, aa) = light(&g.windows[*win].1, w2l, slot, w, p)?;
    let r = |f: f64, a: f64, eps: f32| {
        ((f + eps as f64) / (a + eps as f64)).clamp(0.0, SCALE_MAX as f64)
    };
    Some([r(fs, as_, SCALE_EPS_SUN), r(fa, aa, SCALE_EPS_SKY)])
}

/// Per scene instance, its leaf-area-weighted mean (S_sun, S_sky) over at most `per_model` of
/// its model's leaf points (`points`, per model, model space), for the blend `slot`, `w`.
pub fn instance_means(
    scene: &Scene,
    g: &GlobalGrid,
    points: &[LeafPoints],
    per_model: usize,
    slot: &[i32; 4],
    w: &[f32; 4],
) -> Option<Vec<[f64; 2]>> {
    scene
        .instances
        .iter()
        .enumerate()
        .map(|(k, i)| {
            let pts = &points[i.model];
            let stride = pts.pos.len().div_ceil(per_model.max(1)).max(1);
            let m = i.to_world();
            let (mut s, mut total) = ([0.0; 2], 0.0);
            for (p, &a) in pts.pos.iter().zip(&pts.area).step_by(stride) {
                let v = scale(g, k, slot, w, m.transform_point3(*p))?;
                s[0] += a * v[0];
                s[1] += a * v[1];
                total += a;
            }
            let t = total.max(f64::MIN_POSITIVE);
            Some([s[0] / t, s[1] / t])
        })
        .collect()
}
