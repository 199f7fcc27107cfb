//! The OpenCL layer: one build per process, build logs that name the file, checked kernel
//! signatures, and the shared struct layout.

use forestcl::cl::kernel::{checked_kernel, KernelSig};
use forestcl::cl::layout::LbParams;
use forestcl::cl::program::{build_source, full_source};
use forestcl::cl::runtime;
use forestcl::Error;

#[test]
fn runtime_is_shared_and_layout_was_checked() {
    let a = runtime().unwrap() as *const _;
    let b = runtime().unwrap() as *const _;
    assert_eq!(a, b, "the program must be built once per process");
    assert_eq!(std::mem::size_of::<LbParams>(), 128);
    let src = full_source();
    assert!(src.contains("#line 1 \"lb_step.cl\"") && src.contains("#define LB_Q 19"));
}

#[test]
fn build_failure_returns_the_log_naming_the_file() {
    let rt = runtime().unwrap();
    let src = "#line 1 \"broken.cl\"\nkernel void k(global float *x) { x[0] = undefined_name; }\n";
    match build_source(&rt.context, &rt.device, src, "kernels/broken.cl") {
        Err(Error::KernelBuild { files, log }) => {
            assert_eq!(files, "kernels/broken.cl");
            assert!(
                log.contains("broken.cl") && log.contains("undefined_name"),
                "log: {log}"
            );
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("broken source built"),
    }
}

#[test]
fn kernel_signatures_are_checked() {
    let rt = runtime().unwrap();
    let wrong_type = KernelSig {
        name: "lb_density",
        args: &[
            ("f", "float*"),
            ("rho", "int*"),
            ("p", "LbParams*"),
            ("first", "uint"),
        ],
    };
    let e = checked_kernel(&rt.program, &wrong_type)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("argument 1") && e.contains("int*"), "{e}");
    let wrong_count = KernelSig {
        name: "lb_density",
        args: &[("f", "float*")],
    };
    assert!(checked_kernel(&rt.program, &wrong_count)
        .err()
        .unwrap()
        .to_string()
        .contains("4 arguments"));
    let missing = KernelSig {
        name: "no_such_kernel",
        args: &[],
    };
    assert!(checked_kernel(&rt.program, &missing).is_err());
}
