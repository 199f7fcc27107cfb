//! PNG previews of a bake: a vertical slice through the lattice centre of the ambient solution
//! and of the solution for light travelling straight down (-z, B_6), side by side.

use std::path::Path;

use super::Bake;
use crate::error::Result;
use crate::io::atomic::Outputs;
use crate::io::png::encode;
use crate::io::srgb::srgb;

/// Stages the preview PNG of `bake` at `path` into `out` (nothing for a bake without B_0 or
/// B_6).
pub fn stage_preview(out: &mut Outputs, bake: &Bake, path: &Path) -> Result<()> {
    let [nx, ny, nz] = bake.header.dims;
    let panels: Vec<&[f32]> = [0, 6].iter().filter_map(|&j| bake.field(j, 0)).collect();
    if panels.is_empty() {
        return Ok(());
    }
    let (w, h) = (nx * panels.len() + 4 * (panels.len() - 1), nz);
    let mut img = image::GrayImage::new(w as u32, h as u32);
    let y = ny / 2;
    for (p, field) in panels.iter().enumerate() {
        let max = field.iter().fold(0.0f32, |m, &v| m.max(v)).max(1e-12);
        for z in 0..nz {
            for x in 0..nx {
                let v = field[x + nx * (y + ny * z)] / max;
                // z up: row 0 is the top of the lattice.
                img.put_pixel(
                    (p * (nx + 4) + x) as u32,
                    (nz - 1 - z) as u32,
                    image::Luma([srgb(v)]),
                );
            }
        }
    }
    out.stage(path, &encode(path, &img)?)
}
