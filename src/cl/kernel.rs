//! Kernel creation with the argument list checked against what the host will pass, using the
//! names and types `-cl-kernel-arg-info` exposes.

use opencl3::kernel::Kernel;
use opencl3::program::Program;

use crate::error::{Error, Result};

/// A kernel's expected signature: `(argument name, OpenCL C type name)` in order. Pointer
/// types are written as the compiler reports them, e.g. `float*`.
pub struct KernelSig {
    pub name: &'static str,
    pub args: &'static [(&'static str, &'static str)],
}

pub fn checked_kernel(program: &Program, sig: &KernelSig) -> Result<Kernel> {
    let kernel = Kernel::create(program, sig.name).map_err(|e| Error::KernelMismatch {
        kernel: sig.name.into(),
        detail: format!("cannot create the kernel ({e}); is it defined in kernels/*.cl?"),
    })?;
    let mismatch = |detail: String| Error::KernelMismatch {
        kernel: sig.name.into(),
        detail,
    };
    let n = kernel
        .num_args()
        .map_err(|e| mismatch(format!("cannot query arguments: {e}")))? as usize;
    if n != sig.args.len() {
        return Err(mismatch(format!(
            "kernel takes {n} arguments, host passes {}",
            sig.args.len()
        )));
    }
    for (k, (name, ty)) in sig.args.iter().enumerate() {
        let got_name = kernel.get_arg_name(k as u32).unwrap_or_default();
        let got_ty = kernel.get_arg_type_name(k as u32).unwrap_or_default();
        let clean = |s: &str| s.trim_end_matches('\0').replace(' ', "");
        if clean(&got_name) != *name || clean(&got_ty) != ty.replace(' ', "") {
            return Err(mismatch(format!(
                "argument {k} is `{} {}` in the kernel, host expects `{ty} {name}`",
                clean(&got_ty),
                clean(&got_name)
            )));
        }
    }
    Ok(kernel)
}
