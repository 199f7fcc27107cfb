//! The OpenCL back-end: fused collide-and-push on flat SoA buffers (kernels/lb_step.cl).

use opencl3::command_queue::CommandQueue;
use opencl3::kernel::{ExecuteKernel, Kernel};

use super::problem::Problem;
use super::stepper::Stepper;
use crate::cl::buffer::DeviceBuffer;
use crate::cl::kernel::{checked_kernel, KernelSig};
use crate::cl::layout::LbParams;
use crate::cl::{cl_err, runtime, Runtime};
use crate::error::Result;
use crate::lattice::d3q19::Q;
use crate::lattice::grid::{Boundary, Dims};

const STEP_ARGS: &[(&str, &str)] = &[
    ("f", "float*"),
    ("g", "float*"),
    ("nu", "float*"),
    ("omega", "float*"),
    ("p", "LbParams*"),
];
const STEP_FIXED: KernelSig = KernelSig {
    name: "lb_step_fixed",
    args: STEP_ARGS,
};
const STEP_PERIODIC: KernelSig = KernelSig {
    name: "lb_step_periodic",
    args: STEP_ARGS,
};
const DENSITY: KernelSig = KernelSig {
    name: "lb_density",
    args: &[
        ("f", "float*"),
        ("rho", "float*"),
        ("p", "LbParams*"),
        ("first", "uint"),
    ],
};

pub struct ClStepper {
    rt: &'static Runtime,
    queue: CommandQueue,
    step_kernel: Kernel,
    density_kernel: Kernel,
    dims: Dims,
    bufs: [DeviceBuffer<f32>; 2],
    nu: DeviceBuffer<f32>,
    omega: DeviceBuffer<f32>,
    params: DeviceBuffer<LbParams>,
    rho: DeviceBuffer<f32>,
    local: [usize; 3],
    steps: usize,
}

impl ClStepper {
    pub fn new(problem: &Problem) -> Result<Self> {
        Self::with_local_size(problem, None)
    }

    /// `local_x` overrides the work-group width along x (it must divide nx).
    pub fn with_local_size(problem: &Problem, local_x: Option<usize>) -> Result<Self> {
        let rt = runtime()?;
        let queue = rt.queue()?;
        let d = problem.dims;
        let sig = match problem.boundary {
            Boundary::Periodic => &STEP_PERIODIC,
            Boundary::Fixed(_) => &STEP_FIXED,
        };
        let step_kernel = checked_kernel(&rt.program, sig)?;
        let density_kernel = checked_kernel(&rt.program, &DENSITY)?;
        let padded = pad_state(d, &problem.initial, Q);
        // Both buffers start equal, so ghost-facing boundary directions (never written) hold
        // their fixed values in either buffer.
        let bufs = [
            DeviceBuffer::from_slice(&rt.context, &queue, &padded)?,
            DeviceBuffer::from_slice(&rt.context, &queue, &padded)?,
        ];
        let nu = DeviceBuffer::from_slice(&rt.context, &queue, &pad_state(d, &problem.nu, 1))?;
        let omega = DeviceBuffer::from_slice(&rt.context, &queue, &problem.omega.to_f32())?;
        let params =
            DeviceBuffer::from_slice(&rt.context, &queue, &[lb_params(d, &problem.boundary)])?;
        let rho = DeviceBuffer::new(&rt.context, d.nodes())?;
        let max_wg = rt.info.max_work_group_size.max(1);
        let lx = local_x.unwrap_or_else(|| default_local_x(d.nx, max_wg));
        assert!(d.nx % lx == 0, "local size {lx} must divide nx = {}", d.nx);
        Ok(ClStepper {
            rt,
            queue,
            step_kernel,
            density_kernel,
            dims: d,
            bufs,
            nu,
            omega,
            params,
            rho,
            local: [lx, 1, 1],
            steps: 0,
        })
    }

    pub fn device_name(&self) -> &str {
        &self.rt.info.name
    }

    fn global(&self) -> [usize; 3] {
        self.dims.as_array()
    }
}

/// Widest divisor of nx up to 512 (notes/platform.md: 128-512 fastest for this kernel).
fn default_local_x(nx: usize, max_wg: usize) -> usize {
    let cap = max_wg.min(512);
    (1..=nx.min(cap)).rev().find(|l| nx % l == 0).unwrap_or(1)
}

pub fn lb_params(d: Dims, boundary: &Boundary) -> LbParams {
    let p = d.padded();
    let mut bc = [0.0f32; 20];
    if let Some(v) = boundary.values() {
        bc[..Q].copy_from_slice(v);
    }
    LbParams {
        nx: d.nx as u32,
        ny: d.ny as u32,
        nz: d.nz as u32,
        _pad0: 0,
        px: p[0] as u32,
        py: p[1] as u32,
        pz: p[2] as u32,
        _pad1: 0,
        stride: d.padded_nodes() as u64,
        _pad2: 0,
        bc,
    }
}

/// Compact SoA (`fields` of them) to ghost-padded SoA.
fn pad_state(d: Dims, f: &[f32], fields: usize) -> Vec<f32> {
    let (n, s) = (d.nodes(), d.padded_nodes());
    let mut out = vec![0.0f32; fields * s];
    for i in 0..fields {
        for z in 0..d.nz {
            for y in 0..d.ny {
                let src = i * n + d.index(0, y, z);
                let dst = i * s + d.padded_index(0, y, z);
                out[dst..dst + d.nx].copy_from_slice(&f[src..src + d.nx]);
            }
        }
    }
    out
}

fn unpad_state(d: Dims, p: &[f32], fields: usize) -> Vec<f32> {
    let (n, s) = (d.nodes(), d.padded_nodes());
    let mut out = vec![0.0f32; fields * n];
    for i in 0..fields {
        for z in 0..d.nz {
            for y in 0..d.ny {
                let dst = i * n + d.index(0, y, z);
                let src = i * s + d.padded_index(0, y, z);
                out[dst..dst + d.nx].copy_from_slice(&p[src..src + d.nx]);
            }
        }
    }
    out
}

impl Stepper for ClStepper {
    fn step(&mut self, steps: usize) -> Result<()> {
        let (global, local) = (self.global(), self.local);
        for _ in 0..steps {
            let k = self.steps % 2;
            let (src, dst) = (&self.bufs[k], &self.bufs[1 - k]);
            unsafe {
                ExecuteKernel::new(&self.step_kernel)
                    .set_arg(src.raw())
                    .set_arg(dst.raw())
                    .set_arg(self.nu.raw())
                    .set_arg(self.omega.raw())
                    .set_arg(self.params.raw())
                    .set_global_work_sizes(&global)
                    .set_local_work_sizes(&local)
                    .enqueue_nd_range(&self.queue)
                    .map_err(cl_err("enqueueing lb_step"))?;
            }
            self.steps += 1;
        }
        // Flush so work starts while the host goes on; a blocking read follows for results.
        self.queue.flush().map_err(cl_err("flushing lb_step"))?;
        Ok(())
    }

    fn density(&mut self, first: usize) -> Result<Vec<f32>> {
        let src = &self.bufs[self.steps % 2];
        let first = first as u32;
        unsafe {
            ExecuteKernel::new(&self.density_kernel)
                .set_arg(src.raw())
                .set_arg(self.rho.raw())
                .set_arg(self.params.raw())
                .set_arg(&first)
                .set_global_work_sizes(&self.global())
                .set_local_work_sizes(&self.local)
                .enqueue_nd_range(&self.queue)
                .map_err(cl_err("enqueueing lb_density"))?;
        }
        self.rho.read(&self.queue)
    }

    fn state(&mut self) -> Result<Vec<f32>> {
        let p = self.bufs[self.steps % 2].read(&self.queue)?;
        Ok(unpad_state(self.dims, &p, Q))
    }

    fn steps_taken(&self) -> usize {
        self.steps
    }

    fn finish(&mut self) -> Result<()> {
        self.queue.finish().map_err(cl_err("waiting for the queue"))
    }
}
