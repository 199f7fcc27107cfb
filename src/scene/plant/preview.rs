//! A quick look at a plant: front (x-z) and top (x-y) orthographic views side by side, leaves
//! green and bark brown, shaded by facing, z-buffered. Written beside `forestcl plant` output.

use std::path::Path;

use glam::DVec3;

use super::PlantMesh;
use crate::error::Result;

/// Renders the two views into one RGB image of `2 size x size` pixels.
pub fn render(mesh: &PlantMesh, size: u32) -> image::RgbImage {
    let mut img = image::RgbImage::from_pixel(2 * size, size, image::Rgb([235, 235, 228]));
    let Some((lo, hi)) = mesh.to_mesh().bounds() else {
        return img;
    };
    let extent = (hi - lo).max_element().max(1e-9) * 1.05;
    let centre = (lo + hi) * 0.5;
    // (screen x axis, screen y axis (up), depth axis toward the viewer)
    let views = [
        (DVec3::X, DVec3::Z, -DVec3::Y),
        (DVec3::X, DVec3::Y, DVec3::Z),
    ];
    for (v, &(ax, ay, az)) in views.iter().enumerate() {
        let mut depth = vec![f64::NEG_INFINITY; (size * size) as usize];
        let to_px = |p: DVec3| {
            let q = p - centre;
            (
                (q.dot(ax) / extent + 0.5) * size as f64,
                (0.5 - q.dot(ay) / extent) * size as f64,
                q.dot(az),
            )
        };
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let p = tri.map(|i| mesh.positions[i as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            let light = 0.45 + 0.55 * n.dot(az).abs();
            let base = if mesh.leaf[t] {
                [70.0, 130.0, 45.0]
            } else {
                [105.0, 80.0, 60.0]
            };
            let colour = image::Rgb(base.map(|c: f64| (c * light) as u8));
            let s = p.map(to_px);
            let (x0, x1) = (
                s.iter().map(|q| q.0).fold(f64::MAX, f64::min),
                s.iter().map(|q| q.0).fold(f64::MIN, f64::max),
            );
            let (y0, y1) = (
                s.iter().map(|q| q.1).fold(f64::MAX, f64::min),
                s.iter().map(|q| q.1).fold(f64::MIN, f64::max),
            );
            let area = edge(s[0], s[1], s[2].0, s[2].1);
            if area.abs() < 1e-12 {
                continue;
            }
            for y in (y0.floor().max(0.0) as u32)..(y1.ceil().min(size as f64) as u32) {
                for x in (x0.floor().max(0.0) as u32)..(x1.ceil().min(size as f64) as u32) {
                    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                    let w = [
                        edge(s[1], s[2], px, py),
                        edge(s[2], s[0], px, py),
                        edge(s[0], s[1], px, py),
                    ]
                    .map(|e| e / area);
                    if w.iter().any(|&b| b < 0.0) {
                        continue;
                    }
                    let z = w[0] * s[0].2 + w[1] * s[1].2 + w[2] * s[2].2;
                    let k = (y * size + x) as usize;
                    if z > depth[k] {
                        depth[k] = z;
                        img.put_pixel(x + v as u32 * size, y, colour);
                    }
                }
            }
        }
    }
    img
}

fn edge(a: (f64, f64, f64), b: (f64, f64, f64), x: f64, y: f64) -> f64 {
    (b.0 - a.0) * (y - a.1) - (b.1 - a.1) * (x - a.0)
}

/// Writes the preview as PNG, atomically.
pub fn write(mesh: &PlantMesh, size: u32, path: &Path) -> Result<()> {
    crate::io::png::write_png(path, &render(mesh, size))
}
