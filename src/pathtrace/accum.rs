//! Per-pixel sums of the reference's samples: beauty (and its squares, for the standard
//! error), direct and indirect layers, coverage, and the instance the first pass met. Sums are
//! f64 and added pass by pass in pass order, so they are the same however pixels were split
//! among tiles and ranks. The state file (the bake file's container, magic `FCLREF`) holds
//! them exactly so an interrupted run resumes where its last checkpoint left it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::PassSamples;
use crate::bake::file::{read_container, stage_container};
use crate::bake::Hash64;
use crate::error::{Error, Result};
use crate::io::atomic::Outputs;
use crate::render::camera::Tile;
use crate::render::layout::{
    CH_ALPHA, CH_DEPTH, CH_DIRECT, CH_INDIRECT, CH_INSTANCE, CH_RGB, SHADE_CHANNELS,
};
use crate::render::pixels::Pixels;

pub const MAGIC: &[u8; 8] = b"FCLREF\0\0";
/// 2: the indirect sums hold only camera samples that hit a surface (version 1 counted the
/// sky seen by a pixel's other samples as indirect light under `--match-render 4`).
pub const FORMAT_VERSION: u32 = 2;
/// f64 values per pixel: beauty sum, beauty square sum, direct sum, indirect sum (3 each),
/// coverage; then one f32 instance channel.
const VALUES: usize = 13;

/// What a run is of: a resumed run must match in everything but the passes done.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunKey {
    /// Hash of the scene's geometry, materials, instances and lighting.
    pub scene: Hash64,
    pub width: u32,
    pub height: u32,
    pub seed: u64,
    pub max_depth: u32,
    /// Sun azimuth and elevation, degrees, as bits (exact comparison).
    pub sun_bits: [u64; 2],
    pub camera: super::CameraSampling,
}

impl RunKey {
    /// The run of `s` over `scene` (built into `accel`) at frame `f`.
    pub fn new(
        scene: &crate::scene::Scene,
        accel: &crate::accel::Accel,
        f: &crate::render::job::FrameSpec,
        s: &super::PathSettings,
    ) -> Self {
        RunKey {
            scene: super::scene_hash(scene, accel),
            width: f.width,
            height: f.height,
            seed: s.seed,
            max_depth: s.max_depth,
            sun_bits: [f.sun_azimuth.to_bits(), f.sun_elevation.to_bits()],
            camera: s.camera,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateHeader {
    key: RunKey,
    passes: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Accum {
    pub key: RunKey,
    /// Passes (samples per pixel) every pixel holds.
    pub passes: u32,
    /// Per pixel, [`VALUES`] sums.
    sums: Vec<[f64; VALUES]>,
    /// Per pixel, the instance + 1 the first pass met (0: ground or sky).
    instance: Vec<f32>,
}

impl Accum {
    pub fn new(key: RunKey) -> Self {
        let n = (key.width * key.height) as usize;
        Accum {
            key,
            passes: 0,
            sums: vec![[0.0; VALUES]; n],
            instance: vec![0.0; n],
        }
    }

    /// Adds one pass of `tile` (its pass number is the caller's to keep in order).
    pub fn add(&mut self, tile: Tile, s: &PassSamples, first_pass: bool) {
        for ty in 0..tile.h {
            for tx in 0..tile.w {
                let k = (ty * tile.w + tx) as usize;
                let p = ((tile.y0 + ty) * self.key.width + tile.x0 + tx) as usize;
                let v = &mut self.sums[p];
                for c in 0..3 {
                    let b = s.beauty[k][c] as f64;
                    v[c] += b;
                    v[3 + c] += b * b;
                    v[6 + c] += s.direct[k][c] as f64;
                    v[9 + c] += s.indirect[k][c] as f64;
                }
                v[12] += s.coverage[k] as f64;
                if first_pass {
                    self.instance[p] = s.first[k].max(0.0);
                }
            }
        }
    }

    /// Copies `tile`'s pixels from `other` (another rank's share).
    pub fn take_tile(&mut self, tile: Tile, other: &[u8]) {
        let per = VALUES * 8 + 4;
        for ty in 0..tile.h {
            for tx in 0..tile.w {
                let k = (ty * tile.w + tx) as usize;
                let p = ((tile.y0 + ty) * self.key.width + tile.x0 + tx) as usize;
                let b = &other[k * per..(k + 1) * per];
                for (j, v) in self.sums[p].iter_mut().enumerate() {
                    *v = f64::from_le_bytes(b[8 * j..8 * j + 8].try_into().unwrap());
                }
                self.instance[p] = f32::from_le_bytes(b[VALUES * 8..].try_into().unwrap());
            }
        }
    }

    /// Bytes of `tile`'s pixels in [`Accum::tile_bytes`].
    pub fn tile_len(tile: Tile) -> usize {
        (tile.w * tile.h) as usize * (VALUES * 8 + 4)
    }

    /// `tile`'s pixels as bytes for [`Accum::take_tile`].
    pub fn tile_bytes(&self, tile: Tile) -> Vec<u8> {
        let mut out = Vec::with_capacity((tile.w * tile.h) as usize * (VALUES * 8 + 4));
        for ty in 0..tile.h {
            for tx in 0..tile.w {
                let p = ((tile.y0 + ty) * self.key.width + tile.x0 + tx) as usize;
                for v in self.sums[p] {
                    out.extend_from_slice(&v.to_le_bytes());
                }
                out.extend_from_slice(&self.instance[p].to_le_bytes());
            }
        }
        out
    }

    /// The means as an image (rgb, coverage as alpha, direct and indirect layers, instance
    /// channel), and per channel the standard error of the beauty mean.
    pub fn image(&self) -> (Pixels, [Vec<f32>; 3]) {
        let (w, h) = (self.key.width, self.key.height);
        let mut px = Pixels::new(w, h);
        let mut se: [Vec<f32>; 3] = Default::default();
        let n = self.passes.max(1) as f64;
        for (p, v) in self.sums.iter().enumerate() {
            let o = &mut px.data[p * SHADE_CHANNELS..(p + 1) * SHADE_CHANNELS];
            for c in 0..3 {
                let mean = v[c] / n;
                o[CH_RGB + c] = mean as f32;
                o[CH_DIRECT + c] = (v[6 + c] / n) as f32;
                o[CH_INDIRECT + c] = (v[9 + c] / n) as f32;
                let var = (v[3 + c] / n - mean * mean).max(0.0) * n / (n - 1.0).max(1.0);
                se[c].push((var / n).sqrt() as f32);
            }
            o[CH_ALPHA] = (v[12] / n) as f32;
            o[CH_DEPTH] = f32::INFINITY;
            o[CH_INSTANCE] = self.instance[p];
        }
        (px, se)
    }

    /// Writes the exact state, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut out = Outputs::default();
        self.stage(&mut out, path)?;
        out.commit()
    }

    /// [`Accum::save`] staged into `out`, committed with the checkpoint's images.
    pub fn stage(&self, out: &mut Outputs, path: &Path) -> Result<()> {
        let h = StateHeader {
            key: self.key.clone(),
            passes: self.passes,
        };
        let json = serde_json::to_vec(&h).expect("state header serialises");
        let mut payload = Vec::with_capacity(self.sums.len() * (VALUES * 8 + 4));
        for (v, i) in self.sums.iter().zip(&self.instance) {
            for x in v {
                payload.extend_from_slice(&x.to_le_bytes());
            }
            payload.extend_from_slice(&i.to_le_bytes());
        }
        stage_container(out, path, MAGIC, FORMAT_VERSION, &json, &[&payload])
    }

    /// The state at `path` if it is a run of `key`; Ok(None) when there is none, an error when
    /// it is damaged or of another run (so a resume never mixes two).
    pub fn resume(path: &Path, key: &RunKey) -> Result<Option<Self>> {
        if !path.exists() {
            return Ok(None);
        }
        let (h, bytes) = read_container(path, MAGIC, FORMAT_VERSION, "reference state", |json| {
            let h: StateHeader =
                serde_json::from_slice(json).map_err(|e| format!("corrupt header: {e}"))?;
            let len = (h.key.width as usize)
                .checked_mul(h.key.height as usize)
                .and_then(|n| n.checked_mul(VALUES * 8 + 4))
                .ok_or("corrupt header: its sizes overflow")?;
            Ok((h, len))
        })?;
        if h.key != *key {
            return Err(Error::bad_file(
                path,
                "a reference state of another scene, size, seed, sun or depth: remove it or pass --restart",
            ));
        }
        let mut a = Accum::new(key.clone());
        a.passes = h.passes;
        a.take_tile(Tile::whole(key.width, key.height), &bytes);
        Ok(Some(a))
    }
}
