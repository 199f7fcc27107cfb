//! A compressed bake: per stored block and per field, a 64-bit mask of kept Haar coefficients
//! and where they start; the coefficients themselves as f32 or f16. Blocks are stored
//! block-major (every field of one block together), since a fragment reads one block of up to
//! twelve fields: three blended solutions and B_0, three bands each.
//!
//! Thresholding: each field's coefficients are dropped below `threshold` times the field's
//! largest magnitude, weighted by the square root of the nodes each coefficient spans
//! (level 2 spans 8 times the nodes of level 1), so the cut drops the least squared error
//! first.

use rayon::prelude::*;

use super::access::accessed_blocks;
use super::blocks::{self, cell, gather, BLOCK_VALUES};
use super::haar::{self, axis_function, axis_lerps, support, LEVEL2};
use crate::bake::{Bake, BakeHeader};
pub use crate::config::compression::{Codec, Precision};
use crate::error::{Error, Result};
use crate::lattice::grid::Dims;
use crate::voxels::mesh::Mesh;

/// Index of a block that is not stored.
pub const NOT_STORED: u32 = u32::MAX;
/// Words per (block, slot) entry: mask low, mask high, first value.
pub const ENTRY_WORDS: usize = 3;

#[derive(Clone, Debug, PartialEq)]
pub struct CompressedBake {
    pub header: BakeHeader,
    pub codec: Codec,
    pub blocks: [usize; 3],
    /// Per block (x fastest): its index among the stored blocks, or NOT_STORED.
    pub index: Vec<u32>,
    /// Per stored block, per slot (the bake's solutions in payload order): ENTRY_WORDS. The
    /// value of band b at the n-th kept position is value first + n * bands + b.
    pub entries: Vec<u32>,
    /// Kept coefficients: one f32 per word, or two f16 per word (value k in the low half of
    /// word k / 2 when k is even, so that a little-endian device reads value k at byte 2 k).
    pub words: Vec<u32>,
    /// Number of kept coefficients.
    pub values: usize,
}

impl CompressedBake {
    /// Compresses every field of `b`, storing the blocks marked `used` (access.rs says which
    /// a model's triangles can sample).
    pub fn with_blocks(b: &Bake, used: &[bool], codec: Codec) -> Result<Self> {
        if !(codec.threshold >= 0.0 && codec.threshold.is_finite()) {
            return Err(Error::invalid(
                "compression threshold",
                codec.threshold,
                "must be a finite number >= 0",
            ));
        }
        let dims = dims_of(&b.header)?;
        let g = blocks::grid(dims);
        let n = dims.nodes();
        let fields: Vec<&[f32]> = b.payload.chunks_exact(n).collect();
        let cut: Vec<f32> = fields
            .par_iter()
            .map(|f| codec.threshold * f.iter().fold(0.0f32, |m, v| m.max(v.abs())))
            .collect();
        let mut index = vec![NOT_STORED; used.len()];
        let mut stored = Vec::new();
        for (k, _) in used.iter().enumerate().filter(|(_, &u)| u) {
            index[k] = stored.len() as u32;
            stored.push(k);
        }
        let (slots, bands) = (b.header.slots(), b.header.solved_bands);
        // Per stored block: every slot's mask and kept coefficients (bands interleaved).
        let per_block: Vec<(Vec<u64>, Vec<f32>)> = stored
            .par_iter()
            .map(|&k| {
                let at = blocks::coords(k, g);
                let mut masks = Vec::with_capacity(slots);
                let mut kept = Vec::new();
                for s in 0..slots {
                    let c: Vec<[f32; BLOCK_VALUES]> = (0..bands)
                        .map(|band| {
                            let mut v = gather(fields[s * bands + band], dims, at);
                            haar::forward(&mut v);
                            v
                        })
                        .collect();
                    let mut m = 0u64;
                    for i in 0..BLOCK_VALUES {
                        let weight = if LEVEL2 >> i & 1 == 1 {
                            8f32.sqrt()
                        } else {
                            1.0
                        };
                        let keep = (0..bands).any(|band| {
                            let v = c[band][i];
                            v != 0.0 && v.abs() * weight >= cut[s * bands + band]
                        });
                        if keep {
                            m |= 1 << i;
                            kept.extend(c.iter().map(|c| c[i]));
                        }
                    }
                    masks.push(m);
                }
                (masks, kept)
            })
            .collect();
        let mut entries = Vec::with_capacity(stored.len() * slots * ENTRY_WORDS);
        let mut all = Vec::new();
        for (masks, kept) in &per_block {
            let mut at = all.len();
            for m in masks {
                entries.extend_from_slice(&[*m as u32, (*m >> 32) as u32, at as u32]);
                at += bands * m.count_ones() as usize;
            }
            all.extend_from_slice(kept);
        }
        if all.len() > u32::MAX as usize {
            return Err(Error::invalid(
                "compressed bake",
                format!("{} coefficients", all.len()),
                "exceed the 2^32 one buffer can index; raise the threshold or use smaller lattices",
            ));
        }
        let words = match codec.precision {
            Precision::F32 => all.iter().map(|v| v.to_bits()).collect(),
            Precision::F16 => {
                if let Some(v) = all.iter().find(|v| v.abs() > half::f16::MAX.to_f32()) {
                    return Err(Error::invalid(
                        "compression precision",
                        "f16",
                        &format!(
                            "a coefficient ({v}) exceeds the f16 range; use precision = \"f32\""
                        ),
                    ));
                }
                all.chunks(2)
                    .map(|p| f16_bits(p[0]) | p.get(1).map_or(0, |&v| f16_bits(v) << 16))
                    .collect()
            }
        };
        Ok(CompressedBake {
            header: b.header.clone(),
            codec,
            blocks: g,
            index,
            entries,
            words,
            values: all.len(),
        })
    }

    pub fn dims(&self) -> Dims {
        dims_of(&self.header).expect("checked when made or loaded")
    }

    /// Payload slots held (entries per stored block): BakeHeader::slots.
    pub fn slots(&self) -> usize {
        self.header.slots()
    }

    pub fn bands(&self) -> usize {
        self.header.solved_bands
    }

    /// Fields of the uncompressed bake: slots times bands, [slot][band].
    pub fn fields(&self) -> usize {
        self.slots() * self.bands()
    }

    pub fn stored_blocks(&self) -> usize {
        self.entries.len() / (ENTRY_WORDS * self.slots().max(1))
    }

    /// Kept coefficient `k` as f32.
    pub fn value(&self, k: usize) -> f32 {
        match self.codec.precision {
            Precision::F32 => f32::from_bits(self.words[k]),
            Precision::F16 => {
                half::f16::from_bits((self.words[k / 2] >> (16 * (k % 2))) as u16).to_f32()
            }
        }
    }

    /// The mask of kept positions of `field`'s slot in a stored block, and the index of
    /// `field`'s band at its first kept position (later ones follow every `bands` values).
    fn entry(&self, stored: usize, field: usize) -> (u64, usize) {
        let (slot, band) = (field / self.bands(), field % self.bands());
        let e = &self.entries[(stored * self.slots() + slot) * ENTRY_WORDS..][..ENTRY_WORDS];
        (e[0] as u64 | (e[1] as u64) << 32, e[2] as usize + band)
    }

    /// Trilinear sample of `field` at lattice point q, as the shading kernel computes it: only
    /// the kept coefficients whose basis functions reach the sample's 2^3 nodes, each times
    /// the product of its three 1D basis lerps. 0 in a block that is not stored.
    pub fn sample(&self, field: usize, q: [f32; 3]) -> f32 {
        let (base, t) = cell(q, self.dims());
        let s = self.index[blocks::index(blocks::of_node(base), self.blocks)];
        if s == NOT_STORED {
            return 0.0;
        }
        let l = base.map(|v| v % blocks::B);
        let ax = [0, 1, 2].map(|a| axis_lerps(l[a], t[a]));
        let (mask, start) = self.entry(s as usize, field);
        let mut m = mask & support(l);
        let mut e = 0.0f32;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            let rank = (mask & ((1u64 << i) - 1)).count_ones() as usize;
            let w = ax[0][axis_function(i, 0)]
                * ax[1][axis_function(i, 1)]
                * ax[2][axis_function(i, 2)];
            e += self.value(start + rank * self.bands()) * w;
        }
        e
    }

    /// The 64 reconstructed values of stored block `stored` in `field`, by the full inverse
    /// transform (the independent reconstruction the error measures use).
    pub fn block_values(&self, stored: usize, field: usize) -> [f32; BLOCK_VALUES] {
        let (mask, mut at) = self.entry(stored, field);
        let mut v = [0.0f32; BLOCK_VALUES];
        for (i, c) in v.iter_mut().enumerate() {
            if mask >> i & 1 == 1 {
                *c = self.value(at);
                at += self.bands();
            }
        }
        haar::inverse(&mut v);
        v
    }

    /// Bytes the device holds: block index, entries and coefficients.
    pub fn bytes(&self) -> usize {
        4 * (self.index.len() + self.entries.len() + self.words.len())
    }

    /// Bytes of the uncompressed bake.
    pub fn raw_bytes(&self) -> usize {
        self.header.payload_bytes()
    }

    /// Error of the stored nodes against the bake they came from, over every field's nodes in
    /// stored blocks.
    pub fn field_error(&self, b: &Bake) -> FieldError {
        let d = self.dims();
        let n = d.nodes();
        let g = self.blocks;
        let stored: Vec<usize> = (0..self.index.len())
            .filter(|&k| self.index[k] != NOT_STORED)
            .collect();
        let (sq, count, max) = stored
            .par_iter()
            .map(|&k| {
                let at = blocks::coords(k, g);
                let s = self.index[k] as usize;
                let (mut sq, mut count, mut max) = (0.0f64, 0usize, 0.0f64);
                for f in 0..self.fields() {
                    let raw = &b.payload[f * n..(f + 1) * n];
                    let v = self.block_values(s, f);
                    for z in 0..blocks::B {
                        for y in 0..blocks::B {
                            for x in 0..blocks::B {
                                let p = [
                                    at[0] * blocks::B + x,
                                    at[1] * blocks::B + y,
                                    at[2] * blocks::B + z,
                                ];
                                if p[0] >= d.nx || p[1] >= d.ny || p[2] >= d.nz {
                                    continue;
                                }
                                let r = raw[d.index(p[0], p[1], p[2])] as f64;
                                let e = v[x + 4 * (y + 4 * z)] as f64 - r;
                                sq += e * e;
                                count += 1;
                                max = max.max(r.abs());
                            }
                        }
                    }
                }
                (sq, count, max)
            })
            .reduce(
                || (0.0, 0, 0.0),
                |a, b| (a.0 + b.0, a.1 + b.1, a.2.max(b.2)),
            );
        FieldError {
            squares: sq,
            nodes: count,
            max,
        }
    }
}

/// Squared error summed over `nodes` field values, and their largest magnitude.
#[derive(Clone, Copy, Debug, Default)]
pub struct FieldError {
    pub squares: f64,
    pub nodes: usize,
    pub max: f64,
}

impl FieldError {
    pub fn rmse(&self) -> f64 {
        (self.squares / self.nodes.max(1) as f64).sqrt()
    }

    /// Both errors together.
    pub fn merged(self, o: FieldError) -> FieldError {
        FieldError {
            squares: self.squares + o.squares,
            nodes: self.nodes + o.nodes,
            max: self.max.max(o.max),
        }
    }
}

/// `v` as f16 bits, rounded to nearest; subnormal results (|v| < 6.1e-5) are flushed to zero,
/// so that kernels can decode with integer arithmetic.
fn f16_bits(v: f32) -> u32 {
    let h = half::f16::from_f32(v).to_bits();
    (if h & 0x7C00 == 0 { 0 } else { h }) as u32
}

/// The blocks of `b`'s lattice that `mesh`'s triangles can sample.
pub fn bake_blocks(b: &Bake, mesh: &Mesh) -> Result<Vec<bool>> {
    let m2l = glam::Mat4::from_cols_array(&b.header.model_to_lattice);
    let ground = b.header.ground.is_some();
    Ok(accessed_blocks(mesh, m2l, dims_of(&b.header)?, ground))
}

pub fn dims_of(h: &BakeHeader) -> Result<Dims> {
    Dims::new(h.dims[0], h.dims[1], h.dims[2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compress::blocks::sample_plain;

    /// A two-field "bake" of a smooth field with a sharp edge and an empty region.
    fn bake(d: Dims) -> Bake {
        let f = |k: usize, s: f32| {
            let [x, y, z] = d.coords(k);
            if x < 4 {
                0.0
            } else {
                s * ((x as f32 * 0.3).sin() + (y as f32 * 0.2).cos() * z as f32 * 0.1).abs()
            }
        };
        let payload = (0..d.nodes())
            .map(|k| f(k, 1.0))
            .chain((0..d.nodes()).map(|k| f(k, 18.0)))
            .collect();
        let header = BakeHeader {
            model: "test".into(),
            content_hash: Default::default(),
            key: Default::default(),
            dims: d.as_array(),
            model_to_lattice: glam::Mat4::IDENTITY.to_cols_array(),
            solver: Default::default(),
            bands: crate::scene::optics::default_bands(),
            ground: None,
            moments: false,
            solved_bands: 1,
            solutions: vec![0, 1],
            quantity: crate::bake::Quantity::Scattered,
            stats: Vec::new(),
        };
        Bake { header, payload }
    }

    fn exact() -> Codec {
        Codec {
            threshold: 0.0,
            precision: Precision::F32,
        }
    }

    #[test]
    fn non_finite_coefficients_are_neither_written_nor_loaded() {
        let d = Dims::new(9, 8, 8).unwrap();
        let mut c =
            CompressedBake::with_blocks(&bake(d), &vec![true; blocks::count(d)], exact()).unwrap();
        let path = std::env::temp_dir().join(format!("forestcl-nan-{}.cbake", std::process::id()));
        c.save(&path).unwrap();
        assert!(CompressedBake::load(&path).is_ok());
        let mid = c.words.len() / 2;
        c.words[mid] = f32::NAN.to_bits();
        let e = c.save(&path).unwrap_err().to_string();
        assert!(e.contains("non-finite"), "{e}");
        // The same damage under a valid checksum.
        c.write(&path).unwrap();
        let e = CompressedBake::load(&path).err().unwrap().to_string();
        assert!(e.contains("1 non-finite coefficients"), "{e}");
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn threshold_zero_reproduces_trilinear_samples_across_block_borders() {
        let d = Dims::new(17, 11, 8).unwrap();
        let b = bake(d);
        let all = vec![true; blocks::count(d)];
        let c = CompressedBake::with_blocks(&b, &all, exact()).unwrap();
        let mut g = crate::random::SplitMix64(4);
        let mut points: Vec<[f32; 3]> = (0..2000)
            .map(|_| {
                [
                    g.uniform() * 17.0 - 0.5,
                    g.uniform() * 11.0 - 0.5,
                    g.uniform() * 8.0 - 0.5,
                ]
                .map(|v| v as f32)
            })
            .collect();
        // Exactly on block borders and at the far corner too.
        points.extend([
            [3.0, 3.0, 3.0],
            [2.999, 5.5, 6.0],
            [15.0, 9.0, 6.5],
            [16.0, 10.0, 7.0],
        ]);
        for f in 0..2 {
            let plain = &b.payload[f * d.nodes()..][..d.nodes()];
            for &q in &points {
                let (a, want) = (c.sample(f, q), sample_plain(plain, d, q));
                assert!(
                    (a - want).abs() < 2e-6 * (1.0 + want.abs()),
                    "field {f} at {q:?}: {a} vs {want}"
                );
            }
        }
        // Blocks of zeros keep no coefficient.
        assert!(c
            .entries
            .chunks(ENTRY_WORDS)
            .any(|e| e[0] == 0 && e[1] == 0));
    }

    #[test]
    fn unstored_blocks_cost_nothing_and_sample_zero() {
        let d = Dims::new(12, 12, 12).unwrap();
        let b = bake(d);
        let mut some = vec![false; blocks::count(d)];
        some[5] = true;
        let c = CompressedBake::with_blocks(&b, &some, exact()).unwrap();
        assert_eq!(c.stored_blocks(), 1);
        assert_eq!(c.entries.len(), 2 * ENTRY_WORDS);
        assert_eq!(c.sample(0, [10.5, 10.5, 10.5]), 0.0);
    }

    #[test]
    fn larger_thresholds_store_less_and_err_more_and_f16_is_close() {
        let d = Dims::new(24, 24, 12).unwrap();
        let b = bake(d);
        let all = vec![true; blocks::count(d)];
        let mut last = (usize::MAX, -1.0f64);
        for th in [0.0, 1e-3, 1e-2, 5e-2, 0.2] {
            let c = CompressedBake::with_blocks(
                &b,
                &all,
                Codec {
                    threshold: th,
                    precision: Precision::F32,
                },
            )
            .unwrap();
            let e = c.field_error(&b);
            let (err, max) = (e.rmse(), e.max);
            assert!(max > 17.0);
            assert!(
                c.bytes() <= last.0 && err >= last.1,
                "threshold {th}: {} bytes, rmse {err}",
                c.bytes()
            );
            last = (c.bytes(), err);
        }
        let exact = CompressedBake::with_blocks(&b, &all, exact()).unwrap();
        assert!(last.0 < exact.bytes() / 4);
        let half = CompressedBake::with_blocks(
            &b,
            &all,
            Codec {
                threshold: 0.0,
                precision: Precision::F16,
            },
        )
        .unwrap();
        let e = half.field_error(&b);
        let (err, max) = (e.rmse(), e.max);
        assert!(err < 1e-3 * max, "f16 rounding: rmse {err} of {max}");
        assert!(half.words.len() == half.values.div_ceil(2));
        assert!(exact.field_error(&b).rmse() < 1e-5);
    }
}
