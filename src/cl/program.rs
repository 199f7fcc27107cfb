//! The one OpenCL program: prelude plus every kernels/*.cl file, embedded at compile time and
//! built once per process.

use opencl3::context::Context;
use opencl3::device::Device;
use opencl3::program::Program;

use super::buffer::DeviceBuffer;
use super::kernel::{checked_kernel, KernelSig};
use super::layout::expected_probe;
use super::prelude::prelude;
use super::runtime::Runtime;
use crate::error::{Error, Result};

/// Kernel sources in build order, by file name.
pub const SOURCES: &[(&str, &str)] = &[
    ("lb_step.cl", include_str!("../../kernels/lb_step.cl")),
    ("lb_step_aa.cl", include_str!("../../kernels/lb_step_aa.cl")),
    ("rt_types.cl", include_str!("../../kernels/rt_types.cl")),
    ("trace.cl", include_str!("../../kernels/trace.cl")),
    (
        "bake_sample.cl",
        include_str!("../../kernels/bake_sample.cl"),
    ),
    ("shade.cl", include_str!("../../kernels/shade.cl")),
    (
        "layout_probe.cl",
        include_str!("../../kernels/layout_probe.cl"),
    ),
];

/// Options: argument info for the signature checks; `a*b+c` contraction (notes/platform.md).
pub const BUILD_OPTIONS: &str = "-cl-std=CL1.2 -cl-kernel-arg-info -cl-mad-enable";

/// The full source with `#line` markers, so compiler messages name the file and line.
pub fn full_source() -> String {
    let mut src = prelude();
    for (name, text) in SOURCES {
        src.push_str(&format!("#line 1 \"{name}\"\n"));
        src.push_str(text);
        src.push('\n');
    }
    src
}

pub fn build_program(context: &Context, device: &Device) -> Result<Program> {
    build_source(context, device, &full_source(), &source_names())
}

fn source_names() -> String {
    SOURCES
        .iter()
        .map(|(n, _)| format!("kernels/{n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Builds `src`; a failure returns the compiler's log.
pub fn build_source(context: &Context, device: &Device, src: &str, files: &str) -> Result<Program> {
    let mut program =
        Program::create_from_source(context, src).map_err(|e| Error::KernelBuild {
            files: files.into(),
            log: format!("clCreateProgramWithSource: {e}"),
        })?;
    if let Err(e) = program.build(&[device.id()], BUILD_OPTIONS) {
        let log = program.get_build_log(device.id()).unwrap_or_default();
        return Err(Error::KernelBuild {
            files: files.into(),
            log: format!("{e}\n{log}"),
        });
    }
    Ok(program)
}

const PROBE: KernelSig = KernelSig {
    name: "layout_probe",
    args: &[("out", "uint*")],
};

/// Runs `layout_probe` and compares the device compiler's struct layout with the host's.
pub fn check_layouts(rt: &Runtime) -> Result<()> {
    let kernel = checked_kernel(&rt.program, &PROBE)?;
    let queue = rt.queue()?;
    let want = expected_probe();
    let out = DeviceBuffer::<u32>::new(&rt.context, want.len())?;
    unsafe {
        opencl3::kernel::ExecuteKernel::new(&kernel)
            .set_arg(out.raw())
            .set_global_work_size(1)
            .enqueue_nd_range(&queue)
            .map_err(super::cl_err("running layout_probe"))?;
    }
    let got = out.read(&queue)?;
    if got != want {
        return Err(Error::KernelMismatch {
            kernel: "layout_probe".into(),
            detail: format!(
                "struct layouts (sizes, offsets) on the device are {got:?}, host expects {want:?}"
            ),
        });
    }
    Ok(())
}
