//! The D3Q19 velocity set: the single source of truth for directions and weights.
//!
//! Index convention (shared with the kernels through the generated prelude):
//! - 0: rest
//! - 1 +x, 2 -x, 3 +y, 4 -y, 5 +z, 6 -z (axial, weight 1/12)
//! - 7 (1,1,0), 8 (1,-1,0), 9 (-1,1,0), 10 (-1,-1,0), 11 (1,0,1), 12 (1,0,-1),
//!   13 (-1,0,1), 14 (-1,0,-1), 15 (0,1,1), 16 (0,1,-1), 17 (0,-1,1), 18 (0,-1,-1)
//!   (edge, weight 1/24)
//!
//! `C[i]` is the direction photons in `f_i` *travel*: after one step they sit at `r + C[i]`.
//! The 18 moving directions are the 24 points (+-1,+-1,0,0) of 4D truncated to 3D, so each
//! axial direction appears twice: hence its double weight. The moving weights sum to 1.

/// Number of lattice directions, rest included.
pub const Q: usize = 19;

/// Lattice velocities `c_i` (lattice units per step).
pub const C: [[i32; 3]; Q] = [
    [0, 0, 0],
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
    [1, 1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [-1, -1, 0],
    [1, 0, 1],
    [1, 0, -1],
    [-1, 0, 1],
    [-1, 0, -1],
    [0, 1, 1],
    [0, 1, -1],
    [0, -1, 1],
    [0, -1, -1],
];

/// Weight of each direction in the source term of eqs. (3)-(5); `W[0] = 0` (rest).
pub const W: [f64; Q] = {
    let mut w = [0.0; Q];
    let mut i = 1;
    while i < Q {
        w[i] = if i <= 6 { 1.0 / 12.0 } else { 1.0 / 24.0 };
        i += 1;
    }
    w
};

/// True for the six axial directions 1..=6.
pub const fn is_axial(i: usize) -> bool {
    i >= 1 && i <= 6
}

/// Index of the direction opposite to `i` (`C[OPP[i]] = -C[i]`).
pub const OPP: [usize; Q] = [
    0, 2, 1, 4, 3, 6, 5, 10, 9, 8, 7, 14, 13, 12, 11, 18, 17, 16, 15,
];

/// Index of the lattice direction with velocity `c`, if any.
pub fn index_of(c: [i32; 3]) -> Option<usize> {
    C.iter().position(|&d| d == c)
}

/// Unit vector along `c_i` (zero for the rest direction), in f64.
pub fn unit(i: usize) -> [f64; 3] {
    let c = C[i];
    let len = ((c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) as f64).sqrt();
    if len == 0.0 {
        return [0.0; 3];
    }
    [c[0] as f64 / len, c[1] as f64 / len, c[2] as f64 / len]
}

/// Cosine between the moving directions `i` and `j`.
pub fn cosine(i: usize, j: usize) -> f64 {
    let (a, b) = (unit(i), unit(j));
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_one_and_axial_weighs_double() {
        let s: f64 = W.iter().sum();
        assert!((s - 1.0).abs() < 1e-15);
        assert_eq!(W[1], 2.0 * W[7]);
    }

    #[test]
    fn opposites_are_opposite_and_directions_distinct() {
        for i in 0..Q {
            let (a, b) = (C[i], C[OPP[i]]);
            assert_eq!([a[0] + b[0], a[1] + b[1], a[2] + b[2]], [0, 0, 0]);
            assert_eq!(index_of(C[i]), Some(i));
        }
    }

    #[test]
    fn velocity_set_is_isotropic_to_second_order() {
        // sum_i w_i c_ia c_ib = delta_ab / 2: the 4D set (+-1,+-1,0,0) spreads |c|^2 = 2 over 4 axes.
        for a in 0..3 {
            for b in 0..3 {
                let m: f64 = (0..Q).map(|i| W[i] * (C[i][a] * C[i][b]) as f64).sum();
                let want = if a == b { 0.5 } else { 0.0 };
                assert!((m - want).abs() < 1e-15, "moment {a}{b} = {m}");
            }
        }
    }
}
