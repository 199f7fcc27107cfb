//! Reports people read: what a scene will cost and what it warns of (`scene check`), the
//! solver's error against run time (`lattice run --report`), and the compression sweep's
//! error against ratio and frame time (`compress-report`), and the relit image's error
//! against the reference path tracer, against run time (`eval`). Each writes CSV with SVG plots
//! beside it where a curve says more than a table.

pub mod bake_plan;
pub mod compression;
pub mod convergence;
pub mod eval;
pub mod scene_check;
pub mod stability;
