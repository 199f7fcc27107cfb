//! The time-stepping interface both back-ends (OpenCL kernel, plain-Rust reference) implement.

use crate::error::Result;

pub trait Stepper {
    /// Advances `steps` synchronous updates of eq. (2).
    fn step(&mut self, steps: usize) -> Result<()>;
    /// Sampled density `sum_{i = first..18} f_i` per node, compact layout.
    fn density(&mut self, first: usize) -> Result<Vec<f32>>;
    /// The full state, compact SoA.
    fn state(&mut self) -> Result<Vec<f32>>;
    /// Steps taken since the start state.
    fn steps_taken(&self) -> usize;
    /// Blocks until queued work is done (for timing).
    fn finish(&mut self) -> Result<()> {
        Ok(())
    }
}
