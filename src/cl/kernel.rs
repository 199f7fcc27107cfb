//! Kernels with their argument lists checked twice: at creation against what the compiler
//! reports (`-cl-kernel-arg-info` names and types), and at every launch against the names the
//! host passes, in order, so a signature and its `set_arg` sequence cannot drift apart.

use opencl3::command_queue::CommandQueue;
use opencl3::kernel::Kernel;
use opencl3::program::Program;

use super::buffer::DeviceBuffer;
use super::cl_err;
use crate::error::{Error, Result};

/// A kernel's expected signature: `(argument name, OpenCL C type name)` in order. Pointer
/// types are written as the compiler reports them, e.g. `float*`.
pub struct KernelSig {
    pub name: &'static str,
    pub args: &'static [(&'static str, &'static str)],
}

impl KernelSig {
    pub const fn new(name: &'static str, args: &'static [(&'static str, &'static str)]) -> Self {
        KernelSig { name, args }
    }
}

/// A kernel whose signature was checked.
pub struct CheckedKernel {
    pub kernel: Kernel,
    pub sig: &'static KernelSig,
}

pub fn checked_kernel(program: &Program, sig: &'static KernelSig) -> Result<CheckedKernel> {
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
    Ok(CheckedKernel { kernel, sig })
}

/// One launch: arguments set by name in signature order, then enqueued. A name out of order,
/// a missing or an extra argument is an error naming the kernel, before anything runs.
pub struct Launch<'a> {
    kernel: &'a Kernel,
    sig: &'static KernelSig,
    next: usize,
    wrong: Option<String>,
}

impl<'a> Launch<'a> {
    pub fn new(k: &'a CheckedKernel) -> Self {
        Launch {
            kernel: &k.kernel,
            sig: k.sig,
            next: 0,
            wrong: None,
        }
    }

    /// Sets argument `name`, the next of the signature, to the bytes of `v`.
    fn set<T>(mut self, name: &str, v: &T) -> Self {
        let index = self.next;
        let want = self.sig.args.get(index).map(|a| a.0);
        self.next += 1;
        if self.wrong.is_some() {
            return self;
        }
        if want != Some(name) {
            self.wrong = Some(format!(
                "argument {index} set as `{name}`, the signature has {}",
                want.map_or("no more arguments".into(), |w| format!("`{w}`"))
            ));
            return self;
        }
        // SAFETY: the signature (checked against the kernel at creation) says argument
        // `index` is `name`; buffers pass their cl_mem handle, scalars their value.
        if let Err(e) = unsafe { self.kernel.set_arg(index as u32, v) } {
            self.wrong = Some(format!("setting argument {index} `{name}`: {e}"));
        }
        self
    }

    /// A buffer argument.
    pub fn buf<T: bytemuck::Pod>(self, name: &str, b: &DeviceBuffer<T>) -> Self {
        self.set(name, b.raw())
    }

    /// A scalar argument (`uint`, `float`, ...).
    pub fn scalar<T: bytemuck::Pod>(self, name: &str, v: &T) -> Self {
        self.set(name, v)
    }

    /// Enqueues over `global` work-items (1 to 3 dimensions; local size left to the runtime).
    pub fn run(self, queue: &CommandQueue, global: &[usize]) -> Result<()> {
        self.run_local(queue, global, &[])
    }

    /// Enqueues `n` work-items of uneven cost (rays, samples) in groups of at most `group`
    /// (a power of two): the largest power of two dividing `n` up to it. PoCL's own choice puts
    /// a launch in as few groups as it can (a 128 x 128 tile's 2,048 ray packets in two groups of
    /// 1,024), one per core, so the core whose half of the tile holds less of the tree idles
    /// while the other finishes (docs/platform.md). Sizes stay few, since each new one compiles
    /// anew.
    pub fn run_spread(self, queue: &CommandQueue, n: usize, group: usize) -> Result<()> {
        debug_assert!(group.is_power_of_two());
        let local = if n == 0 {
            1
        } else {
            group.min(1 << n.trailing_zeros())
        };
        self.run_local(queue, &[n], &[local])
    }

    /// Enqueues over `global` work-items in groups of `local` (empty: the runtime's choice).
    pub fn run_local(self, queue: &CommandQueue, global: &[usize], local: &[usize]) -> Result<()> {
        let name = self.sig.name;
        let mut wrong = self.wrong;
        if wrong.is_none() && self.next != self.sig.args.len() {
            wrong = Some(format!(
                "{} of {} arguments set",
                self.next,
                self.sig.args.len()
            ));
        }
        if wrong.is_none() && !(1..=3).contains(&global.len()) {
            wrong = Some(format!("{} work dimensions", global.len()));
        }
        if wrong.is_none() && !local.is_empty() && local.len() != global.len() {
            wrong = Some("local and global work sizes differ in dimensions".into());
        }
        if let Some(detail) = wrong {
            return Err(Error::KernelMismatch {
                kernel: name.into(),
                detail,
            });
        }
        let local_ptr = if local.is_empty() {
            std::ptr::null()
        } else {
            local.as_ptr()
        };
        // SAFETY: every argument is set, by name and in order (checked above), and the sizes
        // point at `global.len()` values.
        unsafe {
            queue.enqueue_nd_range_kernel(
                self.kernel.get(),
                global.len() as u32,
                std::ptr::null(),
                global.as_ptr(),
                local_ptr,
                &[],
            )
        }
        .map_err(cl_err(format!("enqueueing {name}")))?;
        Ok(())
    }
}
