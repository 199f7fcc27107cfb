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

/// Each kernel family's shape on one device, and whether it was forced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Shapes {
    pub shape: Shape,
    pub forced: bool,
    pub sweep: SweepShape,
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
    /// The shapes for a CPU device (`cpu`) or an accelerator, unless `forced`.
    pub fn choose(cpu: bool, forced: Option<Shape>) -> Self {
        let by_device = if cpu { Shape::Cpu } else { Shape::Gpu };
        let shape = forced.unwrap_or(by_device);
        let sweep = match shape {
            Shape::Cpu => SweepShape::Planes,
            Shape::Gpu => SweepShape::Lines,
        };
        Shapes {
            shape,
            forced: forced.is_some(),
            sweep,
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
        write!(
            f,
            "{:?} shape ({how}): transport sweep {sweep}; ray tracing in packets of 8 rays per work-item (the only traversal kernel so far)",
            self.shape
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_device_type_chooses_unless_forced() {
        assert_eq!(Shapes::choose(false, None).sweep, SweepShape::Lines);
        let s = Shapes::choose(true, None);
        assert_eq!(
            (s.shape, s.forced, s.sweep),
            (Shape::Cpu, false, SweepShape::Planes)
        );
        let gpu = parse_forced(Some("gpu")).unwrap();
        let s = Shapes::choose(true, gpu);
        assert_eq!(
            (s.shape, s.forced, s.sweep),
            (Shape::Gpu, true, SweepShape::Lines)
        );
        assert!(s.to_string().contains("forced by FORESTCL_KERNELS"), "{s}");
        assert_eq!(parse_forced(Some(" ")).unwrap(), None);
        let e = parse_forced(Some("fpga")).unwrap_err().to_string();
        assert!(e.contains("FORESTCL_KERNELS") && e.contains("fpga"), "{e}");
    }
}
