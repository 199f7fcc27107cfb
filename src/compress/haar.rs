//! The 3D Haar transform of a 4^3 block, in place: along x, y and z at full resolution, then
//! again on the 2^3 averages. Index of (x, y, z) is x + 4 y + 16 z.

const N: usize = 4;

fn idx(x: usize, y: usize, z: usize) -> usize {
    x + N * (y + N * z)
}

/// One level on the cube of side `s` (4 or 2) at the block's origin, along each axis (in
/// reverse axis order when inverting).
fn level(v: &mut [f32; 64], s: usize, inverse: bool) {
    let h = s / 2;
    let axes = if inverse { [2, 1, 0] } else { [0, 1, 2] };
    for axis in axes {
        let mut out = *v;
        for a in 0..s {
            for b in 0..s {
                let at = |i: usize| match axis {
                    0 => idx(i, a, b),
                    1 => idx(a, i, b),
                    _ => idx(a, b, i),
                };
                for k in 0..h {
                    let (lo, hi, even, odd) = (at(k), at(h + k), at(2 * k), at(2 * k + 1));
                    if inverse {
                        out[even] = v[lo] + v[hi];
                        out[odd] = v[lo] - v[hi];
                    } else {
                        out[lo] = 0.5 * (v[even] + v[odd]);
                        out[hi] = 0.5 * (v[even] - v[odd]);
                    }
                }
            }
        }
        *v = out;
    }
}

/// Values to coefficients (two levels).
pub fn forward(v: &mut [f32; 64]) {
    level(v, 4, false);
    level(v, 2, false);
}

/// Coefficients to values.
pub fn inverse(v: &mut [f32; 64]) {
    level(v, 2, true);
    level(v, 4, true);
}

/// The 1D functions the coefficients of one axis are built from, at node x (0..4) of a block:
/// phi2 = 1, psi2 = +1 on the first pair and -1 on the second (level 2); phi1_k = 1 on pair k,
/// psi1_k = +1, -1 on pair k (level 1). A coefficient's basis function is the product of one
/// per axis ([`axis_function`]), so its trilinear sample is the product of three lerps.
pub const AXIS_FUNCTIONS: usize = 6;

fn axis_value(f: usize, x: usize) -> f32 {
    match f {
        0 => 1.0,
        1 => {
            if x < 2 {
                1.0
            } else {
                -1.0
            }
        }
        2 => (x < 2) as u8 as f32,
        3 => (x >= 2) as u8 as f32,
        4 => [1.0, -1.0, 0.0, 0.0][x],
        _ => [0.0, 0.0, 1.0, -1.0][x],
    }
}

/// Which of the six 1D functions coefficient `i` uses along `axis`: positions with every
/// coordinate below 2 are level 2 (0: average, 1: difference), others level 1 (pair p < 2 an
/// average phi1_p, p >= 2 a difference psi1_(p-2)).
pub fn axis_function(i: usize, axis: usize) -> usize {
    let p = [i & 3, (i >> 2) & 3, i >> 4];
    if p.iter().all(|&c| c < 2) {
        p[axis]
    } else {
        2 + p[axis]
    }
}

/// The six 1D functions lerped between nodes l and l + 1 at fraction t (l in 0..3).
pub fn axis_lerps(l: usize, t: f32) -> [f32; AXIS_FUNCTIONS] {
    let mut v = [0.0; AXIS_FUNCTIONS];
    for (f, x) in v.iter_mut().enumerate() {
        let (a, b) = (axis_value(f, l), axis_value(f, l + 1));
        *x = a + (b - a) * t;
    }
    v
}

/// Positions whose level-1 function along one axis is non-zero on nodes l, l + 1: pair 0
/// (positions 0 and 2) for l <= 1, pair 1 (positions 1 and 3) for l >= 1.
pub fn axis_support(l: usize) -> u32 {
    (if l <= 1 { 0b0101 } else { 0 }) | (if l >= 1 { 0b1010 } else { 0 })
}

/// The level-2 coefficients: positions with x, y, z < 2 (always in the support).
pub const LEVEL2: u64 = 0x0033_0033;

/// Coefficients whose basis function is non-zero on the 2^3 nodes at (l, l + 1) per axis.
pub fn support(l: [usize; 3]) -> u64 {
    let (sx, sy, sz) = (
        axis_support(l[0]) as u64,
        axis_support(l[1]) as u64,
        axis_support(l[2]),
    );
    let x = sx * 0x1111_1111_1111_1111;
    let row: u64 = (0..4)
        .filter(|y| sy >> y & 1 == 1)
        .map(|y| 0xF << (4 * y))
        .sum();
    let y = row * 0x0001_0001_0001_0001;
    let z: u64 = (0..4)
        .filter(|z| sz >> z & 1 == 1)
        .map(|z| 0xFFFF << (16 * z))
        .sum();
    (x & y & z) | LEVEL2
}

/// The kernels' copy of the basis: `RT_HAAR_AXIS[f * 4 + x]` is 1D function f at node x, and
/// `RT_HAAR_LEVEL2` the level-2 positions.
pub fn kernel_defines() -> String {
    let v: Vec<String> = (0..AXIS_FUNCTIONS)
        .flat_map(|f| (0..4).map(move |x| format!("{:.1}f", axis_value(f, x))))
        .collect();
    format!(
        "#define RT_HAAR_FUNCS {AXIS_FUNCTIONS}\n#define RT_HAAR_LEVEL2 0x{LEVEL2:x}UL\n__constant float RT_HAAR_AXIS[{}] = {{{}}};\n",
        4 * AXIS_FUNCTIONS,
        v.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact_to_rounding() {
        let mut g = crate::random::SplitMix64(3);
        let mut v = [0.0f32; 64];
        for x in v.iter_mut() {
            *x = g.uniform() as f32 * 10.0 - 3.0;
        }
        let orig = v;
        forward(&mut v);
        // A constant block has one non-zero coefficient: the mean.
        let mut c = [2.5f32; 64];
        forward(&mut c);
        assert!((c[0] - 2.5).abs() < 1e-6 && c[1..].iter().all(|&x| x.abs() < 1e-6));
        inverse(&mut v);
        for (a, b) in v.iter().zip(&orig) {
            assert!(
                (a - b).abs() <= 4.0 * f32::EPSILON * b.abs().max(1.0),
                "{a} vs {b}"
            );
        }
    }

    #[test]
    fn each_value_is_the_sum_of_its_coefficients_times_the_separable_basis() {
        let mut g = crate::random::SplitMix64(9);
        let mut v = [0.0f32; 64];
        for x in v.iter_mut() {
            *x = g.uniform() as f32 * 4.0 - 1.0;
        }
        let orig = v;
        forward(&mut v);
        for l in [[0, 0, 0], [1, 2, 0], [2, 1, 1], [2, 2, 2]] {
            for t in [[0.0, 0.0, 0.0], [0.3, 0.9, 0.5], [1.0, 1.0, 1.0]] {
                let ax = [
                    axis_lerps(l[0], t[0]),
                    axis_lerps(l[1], t[1]),
                    axis_lerps(l[2], t[2]),
                ];
                let mut sum = 0.0;
                let mut sparse = 0.0;
                let sup = support(l);
                for (i, c) in v.iter().enumerate() {
                    let w: f32 = (0..3).map(|a| ax[a][axis_function(i, a)]).product();
                    sum += c * w;
                    if sup >> i & 1 == 1 {
                        sparse += c * w;
                    } else {
                        assert_eq!(w, 0.0, "coefficient {i} outside the support at {l:?}");
                    }
                }
                let at =
                    |d: [usize; 3]| orig[(l[0] + d[0]) + 4 * ((l[1] + d[1]) + 4 * (l[2] + d[2]))];
                let lerp = |a: f32, b: f32, s: f32| a + (b - a) * s;
                let c = |dy, dz| lerp(at([0, dy, dz]), at([1, dy, dz]), t[0]);
                let want = lerp(
                    lerp(c(0, 0), c(1, 0), t[1]),
                    lerp(c(0, 1), c(1, 1), t[1]),
                    t[2],
                );
                assert!(
                    (sum - want).abs() < 1e-5 && (sparse - want).abs() < 1e-5,
                    "{sum} {sparse} vs {want}"
                );
            }
        }
    }
}
