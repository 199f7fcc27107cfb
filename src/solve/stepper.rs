//! The time-stepping interface both back-ends (OpenCL kernel, plain-Rust reference) implement.

use super::problem::Problem;
use crate::error::Result;
use crate::lattice::d3q19::{C, Q};

/// `J = sum_i f_i c_i` of a compact SoA field of `nodes` nodes, `[axis][node]`.
pub fn flux_of(f: &[f32], nodes: usize) -> Vec<f32> {
    let mut j = vec![0.0f32; 3 * nodes];
    for (i, c) in C.iter().enumerate().skip(1) {
        let fi = &f[i * nodes..(i + 1) * nodes];
        for (axis, &ca) in c.iter().enumerate().filter(|(_, &ca)| ca != 0) {
            let out = &mut j[axis * nodes..(axis + 1) * nodes];
            out.iter_mut()
                .zip(fi)
                .for_each(|(o, v)| *o += ca as f32 * v);
        }
    }
    j
}

pub trait Stepper: Send {
    /// Advances `steps` synchronous updates of eq. (2).
    fn step(&mut self, steps: usize) -> Result<()>;
    /// Sampled density `sum_{i = first..18} f_i` per node, compact layout.
    fn density(&mut self, first: usize) -> Result<Vec<f32>>;
    /// Steps `steps` (>= 1) times and returns the sampled density of the state the *last* step
    /// started from: one step behind, which convergence checks accept in exchange for a
    /// back-end fusing the sum into the update.
    fn step_and_sample(&mut self, steps: usize, first: usize) -> Result<Vec<f32>> {
        assert!(steps >= 1);
        self.step(steps - 1)?;
        let rho = self.density(first)?;
        self.step(1)?;
        Ok(rho)
    }
    /// The full state, compact SoA.
    fn state(&mut self) -> Result<Vec<f32>>;
    /// The flux vector `J = sum_i f_i c_i` per node, compact `[axis][node]` (f_0 does not
    /// move). From the full state: read back once, at the end of a solve.
    fn moment(&mut self) -> Result<Vec<f32>> {
        let f = self.state()?;
        Ok(flux_of(&f, f.len() / Q))
    }
    /// Steps taken since the start state.
    fn steps_taken(&self) -> usize;
    /// Starts over on a new problem of the same lattice and boundary kind, reusing device
    /// memory; `false` if this stepper cannot take it (the caller makes a new one).
    fn reset(&mut self, _problem: &Problem) -> Result<bool> {
        Ok(false)
    }
    /// Blocks until queued work is done (for timing).
    fn finish(&mut self) -> Result<()> {
        Ok(())
    }
}
