//! How a lattice is cut into blocks: 3^3 nodes each, stored as 4^3 values with the forward
//! neighbours (clamped at the lattice edge), so the 2^3 neighbourhood of any sample whose
//! lower corner lies in a block is inside that block. Also the trilinear filter both the
//! compressed and the plain samplers use, with the kernels' clamping.

use crate::lattice::grid::Dims;

/// Block edge in nodes.
pub const B: usize = 3;
/// Values stored per block (4^3).
pub const BLOCK_VALUES: usize = 64;

/// Blocks along x, y and z.
pub fn grid(d: Dims) -> [usize; 3] {
    [d.nx.div_ceil(B), d.ny.div_ceil(B), d.nz.div_ceil(B)]
}

pub fn count(d: Dims) -> usize {
    grid(d).iter().product()
}

/// Index (x fastest) of the block at `b` in a grid of `g` blocks.
pub fn index(b: [usize; 3], g: [usize; 3]) -> usize {
    b[0] + g[0] * (b[1] + g[1] * b[2])
}

/// Position of block `k` in a grid of `g` blocks.
pub fn coords(k: usize, g: [usize; 3]) -> [usize; 3] {
    [k % g[0], (k / g[0]) % g[1], k / (g[0] * g[1])]
}

/// The block holding lattice node `base` (a sample's lower corner, from [`cell`]).
pub fn of_node(base: [usize; 3]) -> [usize; 3] {
    base.map(|v| v / B)
}

/// The 64 values of block (bx, by, bz) of field `f`, at x + 4 y + 16 z.
pub fn gather(f: &[f32], d: Dims, b: [usize; 3]) -> [f32; BLOCK_VALUES] {
    let mut v = [0.0f32; BLOCK_VALUES];
    let n = d.as_array();
    let c = |a: usize, i: usize| (b[a] * B + i).min(n[a] - 1);
    for z in 0..4 {
        for y in 0..4 {
            for x in 0..4 {
                v[x + 4 * (y + 4 * z)] = f[d.index(c(0, x), c(1, y), c(2, z))];
            }
        }
    }
    v
}

/// The lattice node below q (clamped to the lattice, and so that its +1 neighbours exist)
/// and q's fractions, in f32 as the kernels compute them.
pub fn cell(q: [f32; 3], d: Dims) -> ([usize; 3], [f32; 3]) {
    let n = d.as_array();
    let (mut base, mut t) = ([0usize; 3], [0.0f32; 3]);
    for a in 0..3 {
        let c = q[a].clamp(0.0, (n[a] - 1) as f32);
        base[a] = (c.floor() as usize).min(n[a].saturating_sub(2));
        t[a] = c - base[a] as f32;
    }
    (base, t)
}

/// Trilinear interpolation of the 2^3 values `at(dx, dy, dz)` at fractions `t`.
pub fn trilinear(at: impl Fn(usize, usize, usize) -> f32, t: [f32; 3]) -> f32 {
    let lerp = |a: f32, b: f32, s: f32| a + (b - a) * s;
    let c00 = lerp(at(0, 0, 0), at(1, 0, 0), t[0]);
    let c10 = lerp(at(0, 1, 0), at(1, 1, 0), t[0]);
    let c01 = lerp(at(0, 0, 1), at(1, 0, 1), t[0]);
    let c11 = lerp(at(0, 1, 1), at(1, 1, 1), t[0]);
    lerp(lerp(c00, c10, t[1]), lerp(c01, c11, t[1]), t[2])
}

/// Trilinear sample of an uncompressed field at lattice point q (the reference).
pub fn sample_plain(f: &[f32], d: Dims, q: [f32; 3]) -> f32 {
    let (i0, t) = cell(q, d);
    trilinear(
        |dx, dy, dz| f[d.index(i0[0] + dx, i0[1] + dy, i0[2] + dz)],
        t,
    )
}
