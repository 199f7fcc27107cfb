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
    /// Work-items per group of the one-ray kernels: the largest multiple of the device's
    /// preferred multiple within 64 (two warps, one wavefront) and its largest group, else a
    /// power of two; within OpenCL's minimum of 256. No shape uses local memory, so any
    /// device's (OpenCL's minimum is 32 KB) suffices.
    pub ray_group: usize,
    /// What they were chosen from.
    pub facts: Facts,
}

/// What the shapes are chosen from: the device's type and limits as OpenCL reports them (0:
/// not reported).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Facts {
    pub cpu: bool,
    pub compute_units: u32,
    /// Largest work-group.
    pub max_group: usize,
    /// Preferred multiple of a work-group's size (the warp or wavefront on GPUs).
    pub group_multiple: usize,
    pub local_mem_bytes: u64,
    /// Native float vector width.
    pub float_width: u32,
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
    /// The shapes for the device `facts` describe, unless `forced`: the CPU shape for CPU
    /// devices (PoCL's driver runs a group's work-items in turn, vectorised in float8 lanes
    /// where the device has vector units), the GPU shape for the rest.
    pub fn choose(facts: Facts, forced: Option<Shape>) -> Self {
        let (cpu, max_group) = (facts.cpu, facts.max_group);
        let by_device = if cpu { Shape::Cpu } else { Shape::Gpu };
        let shape = forced.unwrap_or(by_device);
        let (sweep, trace, step) = match shape {
            Shape::Cpu => (SweepShape::Planes, TraceShape::Packets, StepShape::Lanes),
            Shape::Gpu => (SweepShape::Lines, TraceShape::Rays, StepShape::Nodes),
        };
        // Within both 64 and the device's limit: whole multiples of its preferred multiple,
        // else the largest power of two.
        let limit = if max_group == 0 {
            64
        } else {
            max_group.min(64)
        };
        let m = facts.group_multiple;
        let ray_group = match m > 0 && m <= limit {
            true => limit / m * m,
            false => 1usize << (usize::BITS - 1 - limit.leading_zeros()),
        };
        Shapes {
            shape,
            forced: forced.is_some(),
            sweep,
            trace,
            step,
            ray_group,
            facts,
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
        let d = &self.facts;
        let known = |v: u64, unit: &str| match v {
            0 => "unreported".to_string(),
            v => format!("{v}{unit}"),
        };
        write!(
            f,
            "{:?} shape ({how}): transport sweep {sweep}; {step}; {trace} (device: {} compute units, work-groups up to {} in multiples of {}, {} local memory unused, float vectors of {})",
            self.shape,
            known(d.compute_units as u64, ""),
            known(d.max_group as u64, ""),
            known(d.group_multiple as u64, ""),
            known(d.local_mem_bytes / 1024, " KB"),
            known(d.float_width as u64, ""),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn device(cpu: bool, max_group: usize, group_multiple: usize) -> Facts {
        Facts {
            cpu,
            compute_units: 8,
            max_group,
            group_multiple,
            local_mem_bytes: 48 << 10,
            float_width: if cpu { 8 } else { 1 },
        }
    }

    #[test]
    fn the_device_type_chooses_unless_forced() {
        let choose = |cpu, max_group, forced| Shapes::choose(device(cpu, max_group, 0), forced);
        let g = choose(false, 1024, None);
        assert_eq!(
            (g.sweep, g.trace, g.ray_group),
            (SweepShape::Lines, TraceShape::Rays, 64)
        );
        let s = choose(true, 4096, None);
        assert_eq!(
            (s.shape, s.forced, s.sweep, s.trace),
            (Shape::Cpu, false, SweepShape::Planes, TraceShape::Packets)
        );
        let gpu = parse_forced(Some("gpu")).unwrap();
        let s = choose(true, 4096, gpu);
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
        assert_eq!(choose(true, 4096, None).step, StepShape::Lanes);
        // A device with small groups gets groups it can run.
        assert_eq!(choose(false, 48, None).ray_group, 32);
        assert_eq!(choose(false, 0, None).ray_group, 64);
        // Groups are whole warps or wavefronts where the device names its multiple.
        let group = |max, m| Shapes::choose(device(false, max, m), None).ray_group;
        assert_eq!(
            (group(1024, 32), group(256, 64), group(256, 48)),
            (64, 64, 48)
        );
        assert_eq!(
            (group(48, 32), group(1024, 128), group(1024, 0)),
            (32, 64, 64)
        );
        assert!(s.to_string().contains("multiples of unreported"), "{s}");
        let nv = Shapes::choose(device(false, 1024, 32), None).to_string();
        assert!(
            nv.contains("in multiples of 32, 48 KB local memory unused"),
            "{nv}"
        );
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
