//! The push OpenCL back-end: fused collide-and-push from one SoA buffer into another
//! (kernels/lb_step.cl). It runs periodic lattices, and on fixed boundaries it is the baseline
//! the in-place back-end (solve/inplace.rs), which time-stepping bakes use, is benchmarked against.

use opencl3::command_queue::CommandQueue;

use super::layout::LbParams;
use super::problem::Problem;
use super::stepper::Stepper;
use crate::cl::buffer::{Blocks, DeviceBuffer};
use crate::cl::kernel::{checked_kernel, CheckedKernel, KernelSig, Launch};
use crate::cl::{cl_err, Runtime};
use crate::error::Result;
use crate::lattice::collision::Coefficients;
use crate::lattice::d3q19::Q;
use crate::lattice::grid::{Boundary, Dims, GHOST, LANES};

const STEP_ARGS: &[(&str, &str)] = &[
    ("f", "float*"),
    ("g", "float*"),
    ("nu", "float*"),
    ("k", "float*"),
    ("p", "LbParams*"),
];
const STEP_FIXED: KernelSig = KernelSig::new("lb_step_fixed", STEP_ARGS);
const STEP_PERIODIC: KernelSig = KernelSig::new("lb_step_periodic", STEP_ARGS);
const STEP_DENSE_FIXED: KernelSig = KernelSig::new("lb_step_dense_fixed", STEP_ARGS);

/// How the kernel applies Omega.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Collision {
    /// Class sums and 14 coefficients from Omega's lattice symmetry (lattice/collision.rs).
    Structured,
    /// The dense 19 x 19 product; fixed boundaries only. The benchmark's baseline.
    Dense,
}
pub(crate) const HOLD: KernelSig = KernelSig {
    name: "lb_hold_faces",
    args: &[("g", "float*"), ("p", "LbParams*"), ("axis", "uint")],
};
pub const DENSITY: KernelSig = KernelSig {
    name: "lb_density",
    args: &[
        ("f", "float*"),
        ("rho", "float*"),
        ("p", "LbParams*"),
        ("first", "uint"),
    ],
};

pub const FLUX: KernelSig = KernelSig {
    name: "lb_flux",
    args: &[("f", "float*"), ("rho3", "float*"), ("p", "LbParams*")],
};

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[
    &STEP_FIXED,
    &STEP_PERIODIC,
    &STEP_DENSE_FIXED,
    &HOLD,
    &DENSITY,
    &FLUX,
];

pub struct ClStepper {
    queue: CommandQueue,
    step_kernel: CheckedKernel,
    density_kernel: CheckedKernel,
    /// Restores the held boundary after each step; None for a periodic lattice.
    hold_kernel: Option<CheckedKernel>,
    dims: Dims,
    bufs: [DeviceBuffer<f32>; 2],
    nu: DeviceBuffer<f32>,
    coef: DeviceBuffer<f32>,
    params: DeviceBuffer<LbParams>,
    rho: DeviceBuffer<f32>,
    local: [usize; 3],
    steps: usize,
    collision: Collision,
}

impl ClStepper {
    pub fn new(rt: &Runtime, problem: &Problem) -> Result<Self> {
        Self::with_options(rt, problem, None, Collision::Structured)
    }

    /// `local` overrides the work-group extent along x and y (each must divide nx, ny).
    pub fn with_options(
        rt: &Runtime,
        problem: &Problem,
        local: Option<[usize; 2]>,
        collision: Collision,
    ) -> Result<Self> {
        if problem.mixture.is_some() {
            // Two-material nodes are only needed by bakes, which run in place.
            return Err(crate::error::Error::invalid(
                "materials",
                "leaf and wood",
                "the push kernels take one material; fixed boundaries run two on the in-place kernels",
            ));
        }
        if problem.boundary.ground().is_some() {
            return Err(crate::error::Error::invalid(
                "boundary",
                "ground",
                "the push kernels hold every face; a ground runs on the in-place kernels",
            ));
        }
        let queue = rt.queue()?;
        let d = problem.dims;
        let sig = match (problem.boundary, collision) {
            (Boundary::Periodic, Collision::Structured) => &STEP_PERIODIC,
            (_, Collision::Structured) => &STEP_FIXED,
            (Boundary::Periodic, Collision::Dense) => {
                return Err(crate::error::Error::invalid(
                    "collision",
                    "dense",
                    "the dense kernel supports fixed boundaries only",
                ))
            }
            (_, Collision::Dense) => &STEP_DENSE_FIXED,
        };
        let step_kernel = checked_kernel(&rt.program, sig)?;
        let density_kernel = checked_kernel(&rt.program, &DENSITY)?;
        let hold_kernel = match problem.boundary {
            Boundary::Periodic => None,
            _ => Some(checked_kernel(&rt.program, &HOLD)?),
        };
        let ctx = &rt.context;
        let stride = d.padded_nodes();
        // Zeroed once: padding and ghost nodes must hold finite values; reset() then writes
        // only real nodes.
        let mut bufs = [
            DeviceBuffer::new(ctx, Q * stride)?,
            DeviceBuffer::new(ctx, Q * stride)?,
        ];
        let mut nu = DeviceBuffer::new(ctx, stride)?;
        for b in bufs.iter_mut().chain([&mut nu]) {
            b.fill(&queue, 0.0)?;
        }
        let coef_len = match collision {
            Collision::Structured => crate::lattice::collision::COUNT,
            Collision::Dense => Q * Q,
        };
        let coef = DeviceBuffer::new(ctx, coef_len)?;
        let params = DeviceBuffer::new(ctx, 1)?;
        let rho = DeviceBuffer::new(ctx, d.nodes())?;
        let max_wg = rt.info.max_work_group_size.max(1);
        let [lx, ly] = local.unwrap_or_else(|| default_local(d.nx, d.ny, max_wg));
        if !d.nx.is_multiple_of(lx) || !d.ny.is_multiple_of(ly) || lx * ly > max_wg {
            return Err(crate::error::Error::invalid(
                "work-group size",
                format!("{lx} x {ly}"),
                &format!(
                    "must divide the lattice ({} x {}) and hold at most {max_wg} work-items",
                    d.nx, d.ny
                ),
            ));
        }
        let mut stepper = ClStepper {
            queue,
            step_kernel,
            density_kernel,
            hold_kernel,
            dims: d,
            bufs,
            nu,
            coef,
            params,
            rho,
            local: [lx, ly, 1],
            steps: 0,
            collision,
        };
        stepper.load(problem)?;
        Ok(stepper)
    }

    /// Writes the problem's density, coefficients, boundary and start state (the start state
    /// into one buffer: every step overwrites all real nodes of the other).
    fn load(&mut self, problem: &Problem) -> Result<()> {
        let d = self.dims;
        self.nu
            .write_blocks(&self.queue, &problem.nu, &lattice_blocks(d, 1))?;
        match self.collision {
            Collision::Structured => self.coef.write(
                &self.queue,
                &Coefficients::from_omega(&problem.omega)?.to_f32(),
            )?,
            Collision::Dense => self.coef.write(&self.queue, &problem.omega.to_f32())?,
        }
        self.params
            .write(&self.queue, &[lb_params(d, &problem.boundary)])?;
        self.bufs[0].write_blocks(&self.queue, &problem.initial(), &lattice_blocks(d, Q))?;
        self.steps = 0;
        Ok(())
    }

    /// Global size of the density and periodic kernels: one work-item per node.
    fn global(&self) -> [usize; 3] {
        self.dims.as_array()
    }

    /// Global and local size of the step kernel.
    fn step_range(&self) -> ([usize; 3], [usize; 3]) {
        match self.hold_kernel {
            // Fixed boundary: LANES nodes per work-item along x.
            Some(_) => lane_range(self.dims, self.local),
            None => (self.global(), self.local),
        }
    }
}

/// Runs a boundary kernel `(buffer, params, axis)` over the three pairs of lattice faces.
pub(crate) fn enqueue_faces(
    queue: &CommandQueue,
    kernel: &CheckedKernel,
    buf: &DeviceBuffer<f32>,
    params: &DeviceBuffer<LbParams>,
    d: Dims,
    members: usize,
) -> Result<()> {
    for (axis, [u, v]) in [[d.ny, d.nz], [d.nx, d.nz], [d.nx, d.ny]]
        .into_iter()
        .enumerate()
    {
        let axis = axis as u32;
        let first = kernel.sig.args[0].0;
        Launch::new(kernel)
            .buf(first, buf)
            .buf("p", params)
            .scalar("axis", &axis)
            .run(queue, &[u, v, members])?;
    }
    Ok(())
}

/// Global size of `lb_density` over `members` lattices of `d`.
pub(crate) fn density_range(d: Dims, members: usize) -> [usize; 3] {
    [d.nx.div_ceil(LANES), d.ny, d.nz * members]
}

/// The arguments the collision kernels (in-place steps, the sweep's source) take after their
/// state buffer, by name: density, the wood share where there is one, coefficients,
/// parameters, and where to sum the density from direction `rho_first` (LB_Q: nowhere).
pub(crate) struct CollisionArgs<'b> {
    pub nu: &'b DeviceBuffer<f32>,
    pub share: Option<&'b DeviceBuffer<f32>>,
    pub coef: &'b DeviceBuffer<f32>,
    pub params: &'b DeviceBuffer<LbParams>,
    pub rho: &'b DeviceBuffer<f32>,
    pub rho_first: u32,
}

impl CollisionArgs<'_> {
    pub(crate) fn set<'a>(&self, run: Launch<'a>) -> Launch<'a> {
        let mut run = run.buf("nu", self.nu);
        if let Some(share) = self.share {
            run = run.buf("wood_share", share);
        }
        run.buf("k", self.coef)
            .buf("p", self.params)
            .buf("rho", self.rho)
            .scalar("rho_first", &self.rho_first)
    }
}

/// Global and local size of a float8-lane kernel for a node work-group shape `local`.
pub(crate) fn lane_range(d: Dims, local: [usize; 3]) -> ([usize; 3], [usize; 3]) {
    let groups = d.nx.div_ceil(LANES);
    let lx = (local[0] / LANES).max(1);
    let lx = (1..=lx)
        .rev()
        .find(|l| groups.is_multiple_of(*l))
        .unwrap_or(1);
    ([groups, d.ny, d.nz], [lx, local[1], 1])
}

/// Work-group shape: a row of up to 256 nodes along x, then rows along y up to 512 work-items
/// (docs/platform.md: 128-512 fastest; the benchmark measured 128 x 2 and 128 x 4 best at
/// 128^3, docs/solver.md).
pub(crate) fn default_local(nx: usize, ny: usize, max_wg: usize) -> [usize; 2] {
    let cap = max_wg.clamp(1, 512);
    let divisor = |n: usize, limit: usize| {
        (1..=n.min(limit).max(1))
            .rev()
            .find(|l| n.is_multiple_of(*l))
            .unwrap_or(1)
    };
    let lx = divisor(nx, cap.min(256));
    [lx, divisor(ny, (cap / lx).min(4))]
}

/// `fields` compact lattice fields against their ghost-padded device storage.
pub(crate) fn lattice_blocks(d: Dims, fields: usize) -> Blocks {
    Blocks {
        fields,
        extent: d.as_array(),
        pitch: d.padded(),
        origin: [GHOST; 3],
    }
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
        ground: boundary.ground().unwrap_or(-1.0),
        _pad3: [0; 3],
    }
}

impl ClStepper {
    /// Enqueues one step, and the face hold after it for a fixed boundary.
    fn launch_step(&mut self) -> Result<()> {
        let (global, local) = self.step_range();
        let k = self.steps % 2;
        let (src, dst) = (&self.bufs[k], &self.bufs[1 - k]);
        Launch::new(&self.step_kernel)
            .buf("f", src)
            .buf("g", dst)
            .buf("nu", &self.nu)
            .buf("k", &self.coef)
            .buf("p", &self.params)
            .run_local(&self.queue, &global, &local)?;
        if let Some(hold) = &self.hold_kernel {
            enqueue_faces(&self.queue, hold, dst, &self.params, self.dims, 1)?;
        }
        self.steps += 1;
        Ok(())
    }
}

impl Stepper for ClStepper {
    fn step(&mut self, steps: usize) -> Result<()> {
        for _ in 0..steps {
            self.launch_step()?;
        }
        // Flush so work starts while the host goes on; a blocking read follows for results.
        self.queue.flush().map_err(cl_err("flushing lb_step"))?;
        Ok(())
    }

    fn density(&mut self, first: usize) -> Result<Vec<f32>> {
        let src = &self.bufs[self.steps % 2];
        let first = first as u32;
        Launch::new(&self.density_kernel)
            .buf("f", src)
            .buf("rho", &self.rho)
            .buf("p", &self.params)
            .scalar("first", &first)
            .run(&self.queue, &density_range(self.dims, 1))?;
        self.rho.read(&self.queue)
    }

    fn state(&mut self) -> Result<Vec<f32>> {
        let d = self.dims;
        self.bufs[self.steps % 2].read_blocks(&self.queue, &lattice_blocks(d, Q))
    }

    fn steps_taken(&self) -> usize {
        self.steps
    }

    fn reset(&mut self, problem: &Problem) -> Result<bool> {
        let same_kind = matches!(
            (problem.boundary, self.hold_kernel.is_some()),
            (Boundary::Fixed(_), true) | (Boundary::Periodic, false)
        );
        if problem.dims != self.dims || !same_kind || problem.mixture.is_some() {
            return Ok(false);
        }
        self.load(problem)?;
        Ok(true)
    }

    fn finish(&mut self) -> Result<()> {
        self.queue.finish().map_err(cl_err("waiting for the queue"))
    }
}
