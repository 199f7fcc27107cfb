//! One compressed field: per block a mask of kept coefficients and where its values start.

use super::haar;
use crate::lattice::grid::Dims;

/// Block edge in nodes (each stored as 4^3 with its forward neighbours).
pub const B: usize = 3;

#[derive(Clone, Debug, PartialEq)]
pub struct CompressedField {
    pub dims: Dims,
    /// Blocks along x, y, z.
    pub blocks: [usize; 3],
    /// Per block: bit i set if coefficient i is stored (0: block not stored, all zero).
    pub mask: Vec<u64>,
    /// Per block: index of its first stored value.
    pub start: Vec<u32>,
    pub values: Vec<f32>,
}

impl CompressedField {
    /// Compresses `f` (compact layout over `dims`), dropping coefficients with |c| < threshold.
    pub fn new(f: &[f32], dims: Dims, threshold: f32) -> Self {
        let blocks = [
            dims.nx.div_ceil(B),
            dims.ny.div_ceil(B),
            dims.nz.div_ceil(B),
        ];
        let (mut mask, mut start, mut values) = (Vec::new(), Vec::new(), Vec::new());
        for bz in 0..blocks[2] {
            for by in 0..blocks[1] {
                for bx in 0..blocks[0] {
                    let mut v = [0.0f32; 64];
                    for z in 0..4 {
                        for y in 0..4 {
                            for x in 0..4 {
                                let c = |b: usize, i: usize, n: usize| (b * B + i).min(n - 1);
                                v[x + 4 * (y + 4 * z)] = f[dims.index(
                                    c(bx, x, dims.nx),
                                    c(by, y, dims.ny),
                                    c(bz, z, dims.nz),
                                )];
                            }
                        }
                    }
                    start.push(values.len() as u32);
                    if v.iter().all(|&x| x == 0.0) {
                        mask.push(0);
                        continue;
                    }
                    haar::forward(&mut v);
                    let mut m = 0u64;
                    for (i, &c) in v.iter().enumerate() {
                        if c != 0.0 && c.abs() >= threshold {
                            m |= 1 << i;
                            values.push(c);
                        }
                    }
                    mask.push(m);
                }
            }
        }
        CompressedField {
            dims,
            blocks,
            mask,
            start,
            values,
        }
    }

    /// The 64 values of block `k` (forward neighbours included).
    pub fn block(&self, k: usize) -> [f32; 64] {
        let mut v = [0.0f32; 64];
        let (m, mut at) = (self.mask[k], self.start[k] as usize);
        if m == 0 {
            return v;
        }
        for (i, c) in v.iter_mut().enumerate() {
            if m >> i & 1 == 1 {
                *c = self.values[at];
                at += 1;
            }
        }
        haar::inverse(&mut v);
        v
    }

    /// Trilinear sample at lattice coordinates q (node centres at integers), clamped to the
    /// lattice, from the one block holding floor(q).
    pub fn sample(&self, q: [f64; 3]) -> f32 {
        let (base, t) = cell(q, self.dims);
        let b = [base[0] / B, base[1] / B, base[2] / B];
        let v = self.block(b[0] + self.blocks[0] * (b[1] + self.blocks[1] * b[2]));
        let l = [base[0] % B, base[1] % B, base[2] % B];
        trilinear(
            |dx, dy, dz| v[(l[0] + dx) + 4 * ((l[1] + dy) + 4 * (l[2] + dz))],
            t,
        )
    }

    /// Stored bytes: values, plus a mask and a start per block.
    pub fn bytes(&self) -> usize {
        4 * self.values.len() + 12 * self.mask.len()
    }
}

/// The lattice node below q (clamped so that its +1 neighbours exist) and q's fractions.
fn cell(q: [f64; 3], dims: Dims) -> ([usize; 3], [f32; 3]) {
    let d = dims.as_array();
    let (mut base, mut t) = ([0usize; 3], [0.0f32; 3]);
    for a in 0..3 {
        let c = q[a].clamp(0.0, (d[a] - 1) as f64);
        base[a] = (c.floor() as usize).min(d[a].saturating_sub(2));
        t[a] = (c - base[a] as f64) as f32;
    }
    (base, t)
}

/// Trilinear interpolation of the 2^3 values `at(dx, dy, dz)` at fractions `t`.
fn trilinear(at: impl Fn(usize, usize, usize) -> f32, t: [f32; 3]) -> f32 {
    let lerp = |a: f32, b: f32, s: f32| a + (b - a) * s;
    let c00 = lerp(at(0, 0, 0), at(1, 0, 0), t[0]);
    let c10 = lerp(at(0, 1, 0), at(1, 1, 0), t[0]);
    let c01 = lerp(at(0, 0, 1), at(1, 0, 1), t[0]);
    let c11 = lerp(at(0, 1, 1), at(1, 1, 1), t[0]);
    lerp(lerp(c00, c10, t[1]), lerp(c01, c11, t[1]), t[2])
}

/// Trilinear sample of an uncompressed field, clamped (the reference for the tests).
pub fn sample_plain(f: &[f32], dims: Dims, q: [f64; 3]) -> f32 {
    let d = dims.as_array();
    let (i0, t) = cell(q, dims);
    trilinear(
        |dx, dy, dz| {
            f[dims.index(
                (i0[0] + dx).min(d[0] - 1),
                (i0[1] + dy).min(d[1] - 1),
                (i0[2] + dz).min(d[2] - 1),
            )]
        },
        t,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(d: Dims) -> Vec<f32> {
        // Smooth with a sharp edge and an empty region, like a bake.
        (0..d.nodes())
            .map(|k| {
                let [x, y, z] = d.coords(k);
                if x < 4 {
                    0.0
                } else {
                    ((x as f32 * 0.3).sin() + (y as f32 * 0.2).cos() * z as f32 * 0.1).abs()
                }
            })
            .collect()
    }

    #[test]
    fn threshold_zero_reproduces_trilinear_samples_across_block_borders() {
        let d = Dims::new(17, 11, 8).unwrap();
        let f = field(d);
        let c = CompressedField::new(&f, d, 0.0);
        let mut g = crate::random::SplitMix64(4);
        for _ in 0..2000 {
            let q = [
                g.uniform() * 17.0 - 0.5,
                g.uniform() * 11.0 - 0.5,
                g.uniform() * 8.0 - 0.5,
            ];
            let (a, b) = (c.sample(q), sample_plain(&f, d, q));
            assert!((a - b).abs() < 1e-5, "at {q:?}: {a} vs {b}");
        }
        // Exactly on block borders too.
        for q in [[3.0, 3.0, 3.0], [2.999, 5.5, 6.0], [15.0, 9.0, 6.5]] {
            assert!((c.sample(q) - sample_plain(&f, d, q)).abs() < 1e-5);
        }
        assert!(c.mask.contains(&0), "empty blocks are not stored");
    }

    #[test]
    fn larger_thresholds_store_less_and_err_more() {
        let d = Dims::new(24, 24, 12).unwrap();
        let f = field(d);
        let mut last = (usize::MAX, -1.0f64);
        for th in [0.0, 1e-3, 1e-2, 5e-2, 0.2] {
            let c = CompressedField::new(&f, d, th);
            let err = (0..d.nodes())
                .map(|k| {
                    let [x, y, z] = d.coords(k);
                    let e = c.sample([x as f64, y as f64, z as f64]) - f[k];
                    (e * e) as f64
                })
                .sum::<f64>()
                .sqrt();
            assert!(
                c.bytes() <= last.0 && err >= last.1,
                "threshold {th}: {} bytes, rmse {err}",
                c.bytes()
            );
            last = (c.bytes(), err);
        }
        assert!(last.0 < CompressedField::new(&f, d, 0.0).bytes());
    }
}
