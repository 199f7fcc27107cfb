//! The one OpenCL program: the prelude and kernel sources every layer registers ([`Parts`]),
//! plus the generated layout probe, built once per process.

use opencl3::command_queue::CommandQueue;
use opencl3::context::Context;
use opencl3::device::Device;
use opencl3::program::Program;

use super::buffer::DeviceBuffer;
use super::kernel::{checked_kernel, KernelSig, Launch};
use super::layout::{expected_probe, probe_source, StructLayout};
use super::prelude::{prelude, Parts};
use crate::error::{Error, Result};

/// Options: argument info for the signature checks; `a*b+c` contraction (faster on PoCL,
/// docs/platform.md).
pub const BUILD_OPTIONS: &str = "-cl-std=CL1.2 -cl-kernel-arg-info -cl-mad-enable";

/// Subnormal floats flushed to zero: light decaying deep inside a dense lattice reaches the
/// subnormal range, where some x86 cores run many times slower (docs/solver.md). Values below
/// 1.2e-38 of a field whose boundary holds O(1) change nothing the tolerance can see.
pub const FLUSH_SUBNORMALS: &str = "-cl-denorms-are-zero";

/// Set (to anything) to build without [`FLUSH_SUBNORMALS`], for measuring what it saves.
pub const KEEP_SUBNORMALS_ENV: &str = "FORESTCL_KEEP_SUBNORMALS";

/// The build options of this process's program.
pub fn build_options() -> String {
    match std::env::var_os(KEEP_SUBNORMALS_ENV) {
        Some(_) => BUILD_OPTIONS.to_string(),
        None => format!("{BUILD_OPTIONS} {FLUSH_SUBNORMALS}"),
    }
}

/// Every layer's parts, in build order.
pub struct ProgramSpec {
    pub parts: Vec<Parts>,
}

impl ProgramSpec {
    pub fn structs(&self) -> Vec<StructLayout> {
        self.parts.iter().flat_map(|p| p.structs.clone()).collect()
    }

    /// The full source with `#line` markers, so compiler messages name the file and line.
    pub fn source(&self) -> String {
        let mut src = prelude(&self.parts);
        for (name, text) in self.parts.iter().flat_map(|p| &p.sources) {
            src.push_str(&format!("#line 1 \"{name}\"\n"));
            src.push_str(text);
            src.push('\n');
        }
        src.push_str("#line 1 \"layout_probe (generated)\"\n");
        src.push_str(&probe_source(&self.structs()));
        src
    }

    pub fn file_names(&self) -> String {
        self.parts
            .iter()
            .flat_map(|p| &p.sources)
            .map(|(n, _)| format!("kernels/{n}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Checks every struct description against its Rust type.
    pub fn check(&self) -> Result<()> {
        for l in self.structs() {
            l.check().map_err(|detail| Error::KernelMismatch {
                kernel: l.name.into(),
                detail,
            })?;
        }
        Ok(())
    }
}

/// Builds `src`; a failure returns the compiler's log.
pub fn build_source(context: &Context, device: &Device, src: &str, files: &str) -> Result<Program> {
    let mut program =
        Program::create_from_source(context, src).map_err(|e| Error::KernelBuild {
            files: files.into(),
            log: format!("clCreateProgramWithSource: {e}"),
        })?;
    if let Err(e) = program.build(&[device.id()], &build_options()) {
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

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[&PROBE];

/// Runs `layout_probe` and compares the device compiler's struct layouts with the host's.
pub fn check_layouts(
    program: &Program,
    context: &Context,
    queue: &CommandQueue,
    structs: &[StructLayout],
) -> Result<()> {
    let kernel = checked_kernel(program, &PROBE)?;
    let want = expected_probe(structs);
    let out = DeviceBuffer::<u32>::new(context, want.len())?;
    Launch::new(&kernel).buf("out", &out).run(queue, &[1])?;
    let got = out.read(queue)?;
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
