//! The OpenCL layer: the runtime a command creates, build logs that name the file, checked kernel
//! signatures and launches, and the shared struct layouts.

mod common;

use forestcl::cl::buffer::DeviceBuffer;
use forestcl::cl::kernel::{checked_kernel, KernelSig, Launch};
use forestcl::cl::program::build_source;
use forestcl::kernels::full_source;
use forestcl::solve::layout::LbParams;
use forestcl::Error;

#[test]
fn runtime_is_created_from_the_registry_and_layout_was_checked() {
    // A command's runtime (tests share one through tests/common) builds the whole registry.
    let rt = common::runtime();
    assert!(!rt.info.name.is_empty());
    assert_eq!(std::mem::size_of::<LbParams>(), 144);
    let src = full_source();
    assert!(src.contains("#line 1 \"lb_step.cl\"") && src.contains("#define LB_Q 19"));
    assert!(src.contains("} LbParams;") && src.contains("kernel void layout_probe"));
}

#[test]
fn build_failure_returns_the_log_naming_the_file() {
    let rt = common::runtime();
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

use forestcl::solve::opencl::DENSITY;

#[test]
fn kernel_signatures_are_checked() {
    let rt = common::runtime();
    const WRONG_TYPE: KernelSig = KernelSig {
        name: "lb_density",
        args: &[
            ("f", "float*"),
            ("rho", "int*"),
            ("p", "LbParams*"),
            ("first", "uint"),
        ],
    };
    let e = checked_kernel(&rt.program, &WRONG_TYPE)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("argument 1") && e.contains("int*"), "{e}");
    const WRONG_COUNT: KernelSig = KernelSig {
        name: "lb_density",
        args: &[("f", "float*")],
    };
    assert!(checked_kernel(&rt.program, &WRONG_COUNT)
        .err()
        .unwrap()
        .to_string()
        .contains("4 arguments"));
    const MISSING: KernelSig = KernelSig {
        name: "no_such_kernel",
        args: &[],
    };
    assert!(checked_kernel(&rt.program, &MISSING).is_err());
    assert!(checked_kernel(&rt.program, &DENSITY).is_ok());
}

#[test]
fn launches_must_set_the_signature_in_order() {
    let rt = common::runtime();
    let k = checked_kernel(&rt.program, &DENSITY).unwrap();
    let q = rt.queue().unwrap();
    let f = DeviceBuffer::<f32>::new(&rt.context, 4).unwrap();
    let p = DeviceBuffer::<LbParams>::new(&rt.context, 1).unwrap();
    let swapped = Launch::new(&k)
        .buf("rho", &f)
        .buf("f", &f)
        .buf("p", &p)
        .scalar("first", &0u32)
        .run(&q, &[1]);
    let e = swapped.err().unwrap().to_string();
    assert!(e.contains("lb_density") && e.contains("`rho`"), "{e}");
    let short = Launch::new(&k).buf("f", &f).run(&q, &[1]);
    assert!(short
        .err()
        .unwrap()
        .to_string()
        .contains("1 of 4 arguments"));
    let long = Launch::new(&k)
        .buf("f", &f)
        .buf("rho", &f)
        .buf("p", &p)
        .scalar("first", &0u32)
        .scalar("extra", &0u32)
        .run(&q, &[1]);
    assert!(long
        .err()
        .unwrap()
        .to_string()
        .contains("no more arguments"));
}

/// A tile read into its place in an image: rows land `pitch` apart from `at`, and nothing
/// else in the host slice changes.
#[test]
fn rows_read_into_place_leave_the_rest_untouched() {
    let rt = common::runtime();
    let q = rt.queue().unwrap();
    let (row, rows, pitch, at) = (3usize, 4usize, 7usize, 9usize);
    let tile: Vec<u32> = (1..=(row * rows) as u32).collect();
    // The buffer is longer than the rows read: only its first row * rows elements go.
    let mut dev = DeviceBuffer::<u32>::new(&rt.context, tile.len() + 5).unwrap();
    let mut data = tile.clone();
    data.extend([99; 5]);
    dev.write(&q, &data).unwrap();
    let mut img = vec![0u32; at + (rows - 1) * pitch + row + 2];
    dev.read_rows_into(&q, (row, rows), &mut img, at, pitch)
        .unwrap();
    let mut want = vec![0u32; img.len()];
    for r in 0..rows {
        want[at + r * pitch..at + r * pitch + row].copy_from_slice(&tile[r * row..(r + 1) * row]);
    }
    assert_eq!(img, want);
}

#[test]
fn lattice_blocks_read_the_same_gathered_on_the_host_or_as_rectangles() {
    use forestcl::cl::buffer::Blocks;
    let rt = common::runtime();
    let queue = rt.queue().unwrap();
    // Three fields of 5 x 3 x 2 inside blocks of 8 x 5 x 4 with the data one node in.
    let b = Blocks {
        fields: 3,
        extent: [5, 3, 2],
        pitch: [8, 5, 4],
        origin: [1, 1, 1],
    };
    let device: Vec<f32> = (0..3 * 8 * 5 * 4).map(|v| v as f32).collect();
    let mut buf = DeviceBuffer::<f32>::new(&rt.context, device.len()).unwrap();
    buf.write(&queue, &device).unwrap();
    let mut want = Vec::new();
    for k in 0..3 {
        for z in 0..2 {
            for y in 0..3 {
                for x in 0..5 {
                    want.push(device[(x + 1) + 8 * ((y + 1) + 5 * (z + 1 + 4 * k))]);
                }
            }
        }
    }
    assert_eq!(buf.read_blocks(&queue, &b).unwrap(), want);
    assert_eq!(buf.read_blocks_rects(&queue, &b).unwrap(), want);
}
