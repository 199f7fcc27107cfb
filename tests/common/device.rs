//! The device for tests and benchmarks (benches/common includes this file too).

/// This test or benchmark binary's OpenCL runtime, created once from the registry of kernel
/// parts (as a command creates its own) and handed to what it runs.
pub fn runtime() -> std::sync::Arc<forestcl::cl::Runtime> {
    static RT: std::sync::OnceLock<std::sync::Arc<forestcl::cl::Runtime>> =
        std::sync::OnceLock::new();
    RT.get_or_init(|| forestcl::kernels::runtime().expect("an OpenCL device (PoCL)"))
        .clone()
}

/// The OpenCL back-end on [`runtime`].
pub fn opencl() -> forestcl::solve::Backend {
    forestcl::solve::Backend::OpenCl(runtime())
}
