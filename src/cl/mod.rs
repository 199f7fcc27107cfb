//! OpenCL plumbing: device discovery and choice, the once-per-process program build from the
//! parts other layers register (crate::kernels), the generated prelude and struct typedefs,
//! and kernels whose signatures and launches are checked. Nothing here knows what a kernel
//! computes.

pub mod buffer;
pub mod kernel;
pub mod layout;
pub mod prelude;
pub mod program;
pub mod runtime;
pub mod shape;

pub use runtime::{list_devices, DeviceInfo, Runtime};

use crate::error::Error;

/// Converts an OpenCL status into the crate error, naming what was being done.
pub(crate) fn cl_err(
    context: impl Into<String>,
) -> impl FnOnce(opencl3::error_codes::ClError) -> Error {
    let context = context.into();
    move |e| Error::OpenCl {
        context,
        code: e.0,
        name: e.to_string(),
    }
}
