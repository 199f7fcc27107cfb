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
}
