//! A steady state and how close a field is to another: the solvers' result, the rows of an
//! error-against-run-time trace, the residual the convergence test judges and the relative
//! errors the reports print.

/// Result of one steady solve.
#[derive(Clone, Debug)]
pub struct SteadyState {
    /// Sampled density per node, compact layout.
    pub density: Vec<f32>,
    /// The flux vector `sum_i f_i c_i`, `[axis][node]`, when the problem asked for it.
    pub moment: Option<Vec<f32>>,
    /// The start field of the direction [`crate::solve::Start::Uncollided`] keeps, from
    /// solvers that build the start themselves (the OpenCL sweep, on the device): the beam a
    /// bake subtracts, exactly as the solve started from it.
    pub start: Option<Vec<f32>>,
    pub steps: usize,
    pub residual: f64,
    pub converged: bool,
    /// Seconds spent stepping and checking.
    pub seconds: f64,
}

/// One row of an error-against-run-time trace.
#[derive(Clone, Copy, Debug)]
pub struct TraceRow {
    pub step: usize,
    /// Seconds of stepping so far (read-backs for the trace itself excluded).
    pub elapsed: f64,
    pub residual: f64,
    /// `max |rho - rho_ref| / max |rho_ref|` against a converged run, if one was given, over
    /// the sampled region (where the residual is judged).
    pub error: Option<f64>,
    /// The same over the whole lattice.
    pub error_all: Option<f64>,
}

pub(crate) fn residual(new: &[f32], old: &[f32], interval: usize, region: Option<&[bool]>) -> f64 {
    let (diff, scale) = max_diff_and_scale(new, old, region);
    if scale == 0.0 {
        return 0.0;
    }
    diff / (interval.max(1) as f64 * scale)
}

/// `(max |a - b|, max |b|)` over the nodes of `region` (all if None), in parallel: this runs
/// on every convergence check.
pub(crate) fn max_diff_and_scale(a: &[f32], b: &[f32], region: Option<&[bool]>) -> (f64, f64) {
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 16;
    let (d, s) = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .enumerate()
        .map(|(c, (a, b))| {
            let inside = |k: usize| region.map(|m| m[c * CHUNK + k]).unwrap_or(true);
            a.iter()
                .zip(b)
                .enumerate()
                .filter(|(k, _)| inside(*k))
                .fold((0.0f32, 0.0f32), |(d, s), (_, (x, y))| {
                    (d.max((x - y).abs()), s.max(y.abs()))
                })
        })
        .reduce(|| (0.0, 0.0), |p, q| (p.0.max(q.0), p.1.max(q.1)));
    (d as f64, s as f64)
}

/// Relative max-norm error of `rho` against `reference`.
pub fn relative_error(rho: &[f32], reference: &[f32]) -> f64 {
    relative_error_in(rho, reference, None)
}

/// Relative max-norm error over the nodes of `region` (all if None).
pub fn relative_error_in(rho: &[f32], reference: &[f32], region: Option<&[bool]>) -> f64 {
    let (diff, scale) = max_diff_and_scale(rho, reference, region);
    if scale == 0.0 {
        diff
    } else {
        diff / scale
    }
}
