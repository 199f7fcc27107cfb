//! Kernel shapes chosen from the device: how each kernel family maps work onto work-items.
//! CPU devices (PoCL's pthread driver runs a group's work-items one after another) want wide
//! work per work-item; GPUs want many light work-items with coalesced access.
//! `FORESTCL_KERNELS=cpu|gpu` overrides the choice, so either shape can be tested on any
//! device (the GPU shape on PoCL and Oclgrind here).

use std::fmt;

use crate::error::{Error, Result};

/// Environment variable that forces a shape.
pub const KERNELS_ENV: &str = "FORESTCL_KERNELS";

/// The two shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    Cpu,
    Gpu,
}

/// How the transport sweep walks the lattice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SweepShape {
    /// A plane of lines per work-item, streamed along rows (CPU).
    Planes,
    /// One line per work-item (GPU).
    Lines,
}

/// How rays are traced (closest and any hits, the fused sun occlusion).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TraceShape {
    /// 8 rays in float8 lanes per work-item (kernels/trace.cl; CPU).
    Packets,
    /// One ray per work-item with its own stack (kernels/trace1.cl; GPU).
    Rays,
}

/// How in-place time stepping (kernels/lb_step_aa.cl) maps nodes onto work-items.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StepShape {
    /// 8 nodes along x in float8 lanes per work-item (CPU).
    Lanes,
    /// One node per work-item, neighbours along x in neighbouring work-items, so a group's
    /// loads of one direction are one contiguous run of the SoA array (GPU).
    Nodes,
}

/// Each kernel family's shape on one device, and whether it was forced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Shapes {
    pub shape: Shape,
    pub forced: bool,
    pub sweep: SweepShape,
    pub trace: TraceShape,
    pub step: StepShape,
    /// Work-items per group of the one-ray kernels: 64 (two warps, one wavefront), or the
    /// device's largest group if that is smaller; within OpenCL's minimum of 256 and without
    /// local memory.
    pub ray_group: usize,
}

/// The shape `forced` ("cpu" or "gpu", as `FORESTCL_KERNELS` gives it) names; None for none.
pub fn parse_forced(forced: Option<&str>) -> Result<Option<Shape>> {
    match forced.map(str::trim).filter(|s| !s.is_empty()) {
        None => Ok(None),
        Some("cpu") => Ok(Some(Shape::Cpu)),
        Some("gpu") => Ok(Some(Shape::Gpu)),
        Some(other) => Err(Error::invalid(
            KERNELS_ENV,
            format!("{other:?}"),
            "must be cpu or gpu (or unset: chosen from the device)",
        )),
    }
}

/// The shape `FORESTCL_KERNELS` forces, read once by whoever creates a runtime.
pub fn forced() -> Result<Option<Shape>> {
    parse_forced(std::env::var(KERNELS_ENV).ok().as_deref())
}

impl Shapes {
    /// The shapes for a CPU device (`cpu`) or an accelerator whose work-groups hold at most
    /// `max_group` work-items (0: unknown), unless `forced`.
    pub fn choose(cpu: bool, max_group: usize, forced: Option<Shape>) -> Self {
        let by_device = if cpu { Shape::Cpu } else { Shape::Gpu };
        let shape = forced.unwrap_or(by_device);
        let (sweep, trace, step) = match shape {
            Shape::Cpu => (SweepShape::Planes, TraceShape::Packets, StepShape::Lanes),
            Shape::Gpu => (SweepShape::Lines, TraceShape::Rays, StepShape::Nodes),
        };
        // The largest power of two within both 64 and the device's limit.
        let limit = if max_group == 0 {
            64
        } else {
            max_group.min(64)
        };
        let ray_group = 1usize << (usize::BITS - 1 - limit.leading_zeros());
        Shapes {
            shape,
            forced: forced.is_some(),
            sweep,
            trace,
            step,
            ray_group,
        }
    }
}

impl fmt::Display for Shapes {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let how = if self.forced {
            format!("forced by {KERNELS_ENV}")
        } else {
            format!("from the device type; {KERNELS_ENV}=cpu|gpu forces one")
        };
        let sweep = match self.sweep {
            SweepShape::Planes => "a plane of lines per work-item",
            SweepShape::Lines => "one line per work-item",
        };
        let trace = match self.trace {
            TraceShape::Packets => "ray tracing in packets of 8 rays per work-item".to_string(),
            TraceShape::Rays => format!(
                "ray tracing one ray per work-item in groups of {}",
                self.ray_group
            ),
        };
        let step = match self.step {
            StepShape::Lanes => "time stepping 8 nodes per work-item",
            StepShape::Nodes => "time stepping one node per work-item",
        };
        write!(
            f,
            "{:?} shape ({how}): transport sweep {sweep}; {step}; {trace}",
            self.shape
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_device_type_chooses_unless_forced() {
        let g = Shapes::choose(false, 1024, None);
        assert_eq!(
            (g.sweep, g.trace, g.ray_group),
            (SweepShape::Lines, TraceShape::Rays, 64)
        );
        let s = Shapes::choose(true, 4096, None);
        assert_eq!(
            (s.shape, s.forced, s.sweep, s.trace),
            (Shape::Cpu, false, SweepShape::Planes, TraceShape::Packets)
        );
        let gpu = parse_forced(Some("gpu")).unwrap();
        let s = Shapes::choose(true, 4096, gpu);
        assert_eq!(
            (s.shape, s.forced, s.sweep, s.trace, s.step),
            (
                Shape::Gpu,
                true,
                SweepShape::Lines,
                TraceShape::Rays,
                StepShape::Nodes
            )
        );
        assert_eq!(Shapes::choose(true, 4096, None).step, StepShape::Lanes);
        // A device with small groups gets groups it can run.
        assert_eq!(Shapes::choose(false, 48, None).ray_group, 32);
        assert_eq!(Shapes::choose(false, 0, None).ray_group, 64);
        assert!(
            s.to_string()
                .contains("one ray per work-item in groups of 64"),
            "{s}"
        );
        assert!(s.to_string().contains("forced by FORESTCL_KERNELS"), "{s}");
        assert_eq!(parse_forced(Some(" ")).unwrap(), None);
        let e = parse_forced(Some("fpga")).unwrap_err().to_string();
        assert!(e.contains("FORESTCL_KERNELS") && e.contains("fpga"), "{e}");
    }
}
