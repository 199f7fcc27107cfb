//! Which blocks shading can read: a fragment samples the bake only at points on the model's
//! own triangles, so blocks that no triangle reaches (empty space, the lattice's padding) are
//! never stored. Conservative: every block overlapping a triangle's lattice-space bounding
//! box, taken through the same clamping as the samplers. A bake with a ground is also read by
//! the ground under the plant (render::ground: the interior at lattice z 0.5 +- 1), so its
//! bottom blocks are stored too.

use glam::{DVec3, Mat4};

use super::blocks::{cell, grid, index, of_node};
use crate::lattice::grid::Dims;
use crate::voxels::mesh::Mesh;

/// Per block (x fastest): whether a sample on some triangle of `mesh`, or with `ground` one of
/// the ground under it, can fall in it. `m2l` is the model-to-lattice transform the renderer
/// uses (f32, as the kernels).
pub fn accessed_blocks(mesh: &Mesh, m2l: Mat4, d: Dims, ground: bool) -> Vec<bool> {
    let g = grid(d);
    let mut used = vec![false; g[0] * g[1] * g[2]];
    if ground {
        // The ground's samples reach lattice z 1.5 (render::ground).
        let top = of_node(cell([0.0, 0.0, 1.5], d).0);
        for z in 0..=top[2] {
            for y in 0..g[1] {
                for x in 0..g[0] {
                    used[index([x, y, z], g)] = true;
                }
            }
        }
    }
    let m = m2l.as_dmat4();
    for t in 0..mesh.triangles.len() {
        let p = mesh.triangle(t).map(|v| m.transform_point3(v));
        // A little slack covers f32 rounding in the kernel's transform.
        let lo = p[0].min(p[1]).min(p[2]) - DVec3::splat(1e-3);
        let hi = p[0].max(p[1]).max(p[2]) + DVec3::splat(1e-3);
        let a = of_node(cell(lo.as_vec3().to_array(), d).0);
        let b = of_node(cell(hi.as_vec3().to_array(), d).0);
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    used[index([x, y, z], g)] = true;
                }
            }
        }
    }
    used
}
