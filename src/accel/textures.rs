//! Materials for the kernels, and their textures packed into one RGBA8 texel buffer (the
//! kernels sample buffers, not images: PoCL samples images in software anyway). Textures wider
//! or taller than [`MAX_SIDE`] are reduced; each file is loaded once.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::layout::{RtMaterial, MAT_ALPHA_TEST, MAT_LEAF, MAT_TEXTURE};
use crate::error::{Error, Result};
use crate::scene::model::{ColourSource, MaterialInfo};
use crate::scene::optics::Band;

pub const MAX_SIDE: u32 = 1024;

/// (colour file, alpha file) and where the packed texture lies: (offset, width, height).
type TexKey = (Option<PathBuf>, Option<PathBuf>);
type TexLoc = (u32, u32, u32);

#[derive(Default)]
pub struct Atlas {
    pub texels: Vec<u32>,
    /// (colour, alpha) file pair -> (offset, w, h).
    loaded: HashMap<TexKey, TexLoc>,
}

fn load(path: &Path) -> Result<image::RgbaImage> {
    let img = image::open(path)
        .map_err(|e| Error::bad_file(path, format!("cannot read texture: {e}")))?;
    let img = if img.width() > MAX_SIDE || img.height() > MAX_SIDE {
        img.resize(MAX_SIDE, MAX_SIDE, image::imageops::FilterType::Triangle)
    } else {
        img
    };
    Ok(img.to_rgba8())
}

impl Atlas {
    /// Adds the colour texture and/or alpha mask; the alpha comes from the mask's alpha (or
    /// grey level when it has none), else from the colour texture's alpha.
    fn add(&mut self, colour: Option<&PathBuf>, alpha: Option<&PathBuf>) -> Result<TexLoc> {
        let key = (colour.cloned(), alpha.cloned());
        if let Some(&v) = self.loaded.get(&key) {
            return Ok(v);
        }
        let base = match colour.or(alpha) {
            Some(p) => load(p)?,
            None => return Ok((0, 0, 0)),
        };
        let (w, h) = base.dimensions();
        let mut img = base;
        if let (Some(a), Some(_)) = (alpha, colour) {
            if Some(a) != colour {
                let raw = image::open(a)
                    .map_err(|e| Error::bad_file(a, format!("cannot read texture: {e}")))?;
                let has_alpha = raw.color().has_alpha();
                let mask = image::imageops::resize(
                    &raw.to_rgba8(),
                    w,
                    h,
                    image::imageops::FilterType::Nearest,
                );
                for (p, m) in img.pixels_mut().zip(mask.pixels()) {
                    p.0[3] = if has_alpha {
                        m.0[3]
                    } else {
                        ((m.0[0] as u32 + m.0[1] as u32 + m.0[2] as u32) / 3) as u8
                    };
                }
            }
        }
        let offset = self.texels.len() as u32;
        self.texels
            .extend(img.pixels().map(|p| u32::from_le_bytes(p.0)));
        let v = (offset, w, h);
        self.loaded.insert(key, v);
        Ok(v)
    }

    /// Mean and largest colour (0..1 per channel) over the opaque texels of a packed texture.
    fn colour_stats(&self, (offset, w, h): TexLoc) -> ([f64; 3], [f64; 3]) {
        let (mut sum, mut max, mut n) = ([0.0f64; 3], [0.0f64; 3], 0usize);
        for &t in &self.texels[offset as usize..(offset + w * h) as usize] {
            let p = t.to_le_bytes();
            if p[3] < 128 {
                continue;
            }
            n += 1;
            for c in 0..3 {
                let v = p[c] as f64 / 255.0;
                sum[c] += v;
                max[c] = max[c].max(v);
            }
        }
        (sum.map(|s| s / n.max(1) as f64), max)
    }
}

/// (reflectance, transmittance) of the band named `name`, or of the first band.
fn band_rt(bands: &[Band], name: &str) -> (f64, f64) {
    let b = bands.iter().find(|b| b.name == name).unwrap_or(&bands[0]);
    (b.reflectance, b.transmittance)
}

/// The kernel's material for `info`. Leaves transmit `kd t / r` per band of the model's
/// optics. Leaves coloured by their optics reflect r and transmit t per band (on average over a
/// colour texture's opaque texels, which keep their pattern), as the bake scatters them.
pub fn material(info: &MaterialInfo, bands: &[Band], atlas: &mut Atlas) -> Result<RtMaterial> {
    let (offset, w, h) = atlas.add(info.diffuse_texture.as_ref(), info.alpha_texture.as_ref())?;
    let mut kd = info.kd;
    if info.leaf && info.colour == ColourSource::Optics {
        let (mean, max) = match info.diffuse_texture {
            Some(_) => atlas.colour_stats((offset, w, h)),
            None => ([1.0; 3], [1.0; 3]),
        };
        for (c, name) in ["red", "green", "blue"].iter().enumerate() {
            let (r, _) = band_rt(bands, name);
            // kd times the brightest texel stays a reflectance.
            kd[c] = (r / mean[c].max(1e-3)).min(1.0 / max[c].max(1e-3)) as f32;
        }
    }
    let info = &MaterialInfo { kd, ..info.clone() };
    let mut flags = 0;
    if info.leaf {
        flags |= MAT_LEAF;
    }
    if info.alpha_texture.is_some() {
        flags |= MAT_ALPHA_TEST;
    }
    if info.diffuse_texture.is_some() {
        flags |= MAT_TEXTURE;
    }
    let kt = if info.leaf {
        let mut kt = [0.0f32; 4];
        for (c, name) in ["red", "green", "blue"].iter().enumerate() {
            let (r, t) = band_rt(bands, name);
            kt[c] = if r > 0.0 {
                (info.kd[c] as f64 * t / r).min(1.0) as f32
            } else {
                t as f32
            };
        }
        kt
    } else {
        [0.0; 4]
    };
    Ok(RtMaterial {
        kd: [info.kd[0], info.kd[1], info.kd[2], 0.0],
        ks: [info.ks[0], info.ks[1], info.ks[2], info.shininess],
        kt,
        tex_offset: offset,
        tex_w: w,
        tex_h: h,
        flags,
    })
}

/// Texel (RGBA, 0..1) at texture coordinates (u, v), nearest, wrapping; OBJ v = 0 is the
/// bottom row. The kernels sample the same way (kernels/rt_types.cl, rt_texel).
pub fn texel(m: &RtMaterial, texels: &[u32], u: f32, v: f32) -> [f32; 4] {
    if m.tex_w == 0 {
        return [1.0; 4];
    }
    let fu = u - u.floor();
    let fv = 1.0 - (v - v.floor());
    let x = ((fu * m.tex_w as f32) as u32).min(m.tex_w - 1);
    let y = ((fv * m.tex_h as f32) as u32).min(m.tex_h - 1);
    let p = texels[(m.tex_offset + y * m.tex_w + x) as usize].to_le_bytes();
    p.map(|c| c as f32 / 255.0)
}
