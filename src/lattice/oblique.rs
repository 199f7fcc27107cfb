//! Oblique steps: an edge direction's step is sqrt 2 long, so it meets more of a node's
//! matter than an axial one. A node of density nu (the chance that a unit step meets a leaf,
//! `1 - exp(-G A / lambda^2)`) is met by an edge step with chance `1 - (1 - nu)^sqrt 2`.
//!
//! The paper attenuates every step alike, so light along the twelve edge directions crossed a
//! crown with sqrt 2 too little loss per metre (docs/lighting-model.md, defect 3). forestcl
//! scales each column of the collision by its direction's density: the update is
//! `f + Omega (nu_j f_j)`, which keeps every column sum (conservation) and positivity. The
//! kernels (generated in lattice/collision.rs), the plain-Rust reference and the uncollided
//! march all use [`edge_density`].

/// Length of an edge step in lattice units.
pub const EDGE_STEP: f32 = std::f32::consts::SQRT_2;

/// Below this density the ratio takes its limit sqrt 2 (its error is below 1e-4 there).
pub const NU_SMALL: f32 = 1e-4;

/// Densities are capped just below 1 inside the logarithm.
pub const NU_CAP: f32 = 0.999_999;

/// Edge density over node density, `(1 - (1 - nu)^sqrt 2) / nu`: sqrt 2 at nu -> 0, 1 at 1.
pub fn edge_ratio(nu: f32) -> f32 {
    if nu > NU_SMALL {
        (1.0 - (EDGE_STEP * (1.0 - nu.min(NU_CAP)).ln()).exp()) / nu
    } else {
        EDGE_STEP
    }
}

/// The chance that an edge step through a node of density `nu` meets its matter.
pub fn edge_density(nu: f32) -> f32 {
    nu * edge_ratio(nu)
}

/// The same ratio as OpenCL C, over the expression `nu` (a scalar or vector of floats).
pub fn edge_ratio_source(nu: &str) -> String {
    format!(
        "(({nu}) > {NU_SMALL:e}f ? (1.0f - exp({EDGE_STEP:.9}f * log(1.0f - min(({nu}), {NU_CAP:.6}f)))) / ({nu}) : {EDGE_STEP:.9}f)"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_density_is_two_steps_of_matter_in_sqrt_2_lengths() {
        assert_eq!(edge_density(0.0), 0.0);
        assert!((edge_density(1.0) - 1.0).abs() < 1e-6);
        for nu in [1e-5f32, 1e-3, 0.1, 0.5, 0.9, 0.99] {
            let exact = 1.0 - (1.0 - nu as f64).powf(std::f64::consts::SQRT_2);
            let got = edge_density(nu) as f64;
            assert!(
                (got - exact).abs() < 2e-6 + 1e-4 * nu as f64,
                "nu = {nu}: {got} vs {exact}"
            );
            assert!(got >= nu as f64 && got <= 1.0);
        }
        // Two edge steps meet as much matter as sqrt 2 x 2 axial ones would, by composition.
        let nu = 0.3f32;
        let two = 1.0 - (1.0 - edge_density(nu)).powi(2);
        assert!((two as f64 - (1.0 - 0.7f64.powf(2.0 * std::f64::consts::SQRT_2))).abs() < 1e-5);
        assert!(edge_ratio_source("n").contains("log(1.0f - min((n), 0.999999f))"));
    }
}
