//! The in-place OpenCL back-end for fixed boundaries (kernels/lb_step_aa.cl): one buffer, even
//! and odd steps alternating, so stores hit the lines their loads fetched. Same collision code,
//! lanes and ghost padding as the push back-end ([`super::opencl::ClStepper`]).
//!
//! A stepper may hold a batch: several problems of equal dims and optics (windows of the
//! coarse grid), each a member with its own block of every buffer and its own parameters, all
//! stepped by the same launches (kernels/lb_step_aa.cl). Small lattices are launch-bound, so a
//! batch of B costs about what one member does. One member is the plain lattice.

use opencl3::command_queue::CommandQueue;

use super::layout::LbParams;
use super::opencl::{
    default_local, density_range, enqueue_faces, lane_range, lattice_blocks, lb_params,
    CollisionArgs, DENSITY,
};
use super::problem::Problem;
use super::stepper::Stepper;
use crate::cl::buffer::DeviceBuffer;
use crate::cl::kernel::{checked_kernel, CheckedKernel, KernelSig, Launch};
use crate::cl::shape::StepShape;
use crate::cl::{cl_err, Runtime};
use crate::error::{Error, Result};
use crate::lattice::collision::{Coefficients, COUNT};
use crate::lattice::d3q19::{C, OPP, Q};
use crate::lattice::grid::{for_each_boundary_node, Dims, LANES};

const STEP_ARGS: &[(&str, &str)] = &[
    ("a", "float*"),
    ("nu", "float*"),
    ("k", "float*"),
    ("p", "LbParams*"),
    ("rho", "float*"),
    ("rho_first", "uint"),
];
const MIXED_ARGS: &[(&str, &str)] = &[
    ("a", "float*"),
    ("nu", "float*"),
    ("wood_share", "float*"),
    ("k", "float*"),
    ("p", "LbParams*"),
    ("rho", "float*"),
    ("rho_first", "uint"),
];
const EVEN: KernelSig = KernelSig::new("lb_aa_even", STEP_ARGS);
const ODD: KernelSig = KernelSig::new("lb_aa_odd", STEP_ARGS);
const EVEN_MIXED: KernelSig = KernelSig::new("lb_aa_even_mixed", MIXED_ARGS);
const ODD_MIXED: KernelSig = KernelSig::new("lb_aa_odd_mixed", MIXED_ARGS);
// The GPU shape (StepShape::Nodes): one node per work-item.
const EVEN1: KernelSig = KernelSig::new("lb_aa1_even", STEP_ARGS);
const ODD1: KernelSig = KernelSig::new("lb_aa1_odd", STEP_ARGS);
const EVEN1_MIXED: KernelSig = KernelSig::new("lb_aa1_even_mixed", MIXED_ARGS);
const ODD1_MIXED: KernelSig = KernelSig::new("lb_aa1_odd_mixed", MIXED_ARGS);
const HOLD: KernelSig = KernelSig {
    name: "lb_aa_hold",
    args: &[("a", "float*"), ("p", "LbParams*"), ("axis", "uint")],
};
const GROUND: KernelSig = KernelSig {
    name: "lb_aa_ground",
    args: &[("a", "float*"), ("p", "LbParams*")],
};
const DENSITY_ODD: KernelSig = KernelSig {
    name: "lb_aa_density_odd",
    args: &[
        ("a", "float*"),
        ("rho", "float*"),
        ("p", "LbParams*"),
        ("first", "uint"),
    ],
};

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[
    &EVEN,
    &ODD,
    &EVEN_MIXED,
    &ODD_MIXED,
    &EVEN1,
    &ODD1,
    &EVEN1_MIXED,
    &ODD1_MIXED,
    &HOLD,
    &GROUND,
    &DENSITY_ODD,
];

pub struct InPlaceStepper {
    queue: CommandQueue,
    even: CheckedKernel,
    odd: CheckedKernel,
    hold: CheckedKernel,
    /// The ground's reflection after each odd step, when the bottom face is a ground.
    ground: Option<CheckedKernel>,
    density_even: CheckedKernel,
    density_odd: CheckedKernel,
    dims: Dims,
    /// Members of the batch (1: one lattice).
    members: usize,
    /// Held values per member.
    bc: Vec<[f32; Q]>,
    /// Per member, the start field of the direction its problem keeps (Start::Uncollided),
    /// the beam a bake subtracts: taken from the start this stepper builds anyway.
    kept: Vec<Option<Vec<f32>>>,
    a: DeviceBuffer<f32>,
    nu: DeviceBuffer<f32>,
    /// Second material's share per node, when the problem has one (the `_mixed` kernels).
    share: Option<DeviceBuffer<f32>>,
    coef: DeviceBuffer<f32>,
    params: DeviceBuffer<LbParams>,
    rho: DeviceBuffer<f32>,
    rho_padded: DeviceBuffer<f32>,
    local: [usize; 3],
    /// Nodes per work-item of the step kernels (the device's StepShape).
    shape: StepShape,
    steps: usize,
}

impl InPlaceStepper {
    pub fn new(rt: &Runtime, problem: &Problem) -> Result<Self> {
        Self::with_local_size(rt, problem, None)
    }

    /// `local`: work-group extent in nodes along x and y.
    pub fn with_local_size(
        rt: &Runtime,
        problem: &Problem,
        local: Option<[usize; 2]>,
    ) -> Result<Self> {
        Self::build(rt, std::slice::from_ref(problem), local, rt.shapes.step)
    }

    /// A batch of problems stepped together; see [`batchable`] for what they must share.
    pub fn batch(rt: &Runtime, problems: &[Problem]) -> Result<Self> {
        Self::build(rt, problems, None, rt.shapes.step)
    }

    /// A batch stepped in `shape` whatever the device's (tests compare the two).
    pub fn batch_shaped(rt: &Runtime, problems: &[Problem], shape: StepShape) -> Result<Self> {
        Self::build(rt, problems, None, shape)
    }

    fn build(
        rt: &Runtime,
        problems: &[Problem],
        local: Option<[usize; 2]>,
        shape: StepShape,
    ) -> Result<Self> {
        let problem = problems.first().expect("a batch has a member");
        if problem.boundary.values().is_none() {
            return Err(Error::invalid(
                "boundary",
                "periodic",
                "the in-place update is for fixed boundaries",
            ));
        }
        if let Some(p) = problems.iter().find(|p| !batchable(problem, p)) {
            return Err(Error::invalid(
                "batch member",
                format!("{:?}", p.dims),
                "differs from the first in dims, optics, materials or boundary kind",
            ));
        }
        let members = problems.len();
        let queue = rt.queue()?;
        let d = problem.dims;
        let ctx = &rt.context;
        let stride = d.padded_nodes();
        // load() writes all of `a`, `nu` and `share`, ghost and padding nodes as zeros.
        let a = DeviceBuffer::new(ctx, members * Q * stride)?;
        let nu = DeviceBuffer::new(ctx, members * stride)?;
        let [lx, ly] =
            local.unwrap_or_else(|| default_local(d.nx, d.ny, rt.info.max_work_group_size.max(1)));
        let mixed = problem.mixture.is_some();
        let share = match mixed {
            true => Some(DeviceBuffer::new(ctx, members * stride)?),
            false => None,
        };
        let (even, odd) = match (mixed, shape) {
            (true, StepShape::Lanes) => (&EVEN_MIXED, &ODD_MIXED),
            (false, StepShape::Lanes) => (&EVEN, &ODD),
            (true, StepShape::Nodes) => (&EVEN1_MIXED, &ODD1_MIXED),
            (false, StepShape::Nodes) => (&EVEN1, &ODD1),
        };
        let mut st = InPlaceStepper {
            even: checked_kernel(&rt.program, even)?,
            odd: checked_kernel(&rt.program, odd)?,
            hold: checked_kernel(&rt.program, &HOLD)?,
            ground: match problem.boundary.ground() {
                Some(_) => Some(checked_kernel(&rt.program, &GROUND)?),
                None => None,
            },
            density_even: checked_kernel(&rt.program, &DENSITY)?,
            density_odd: checked_kernel(&rt.program, &DENSITY_ODD)?,
            dims: d,
            members,
            bc: Vec::new(),
            kept: Vec::new(),
            a,
            nu,
            share,
            coef: DeviceBuffer::new(ctx, if mixed { 2 * COUNT } else { COUNT })?,
            params: DeviceBuffer::new(ctx, members)?,
            rho: DeviceBuffer::new(ctx, members * d.nodes())?,
            rho_padded: DeviceBuffer::new(ctx, members * stride)?,
            local: [lx, ly, 1],
            shape,
            steps: 0,
            queue,
        };
        st.load(problems)?;
        Ok(st)
    }

    /// The members' matter, optics (the first's: all share them), held values and start
    /// states, each into its own block.
    fn load(&mut self, problems: &[Problem]) -> Result<()> {
        let (d, b, q) = (self.dims, problems.len(), &self.queue);
        assert_eq!(b, self.members);
        let nu: Vec<f32> = problems.iter().flat_map(|p| p.nu.iter().copied()).collect();
        self.nu.write_blocks(q, &nu, &lattice_blocks(d, b))?;
        let problem = &problems[0];
        let first = Coefficients::from_omega(&problem.omega)?;
        match (&problem.mixture, &mut self.share) {
            (Some(m), Some(buf)) => {
                let share: Vec<f32> = problems
                    .iter()
                    .flat_map(|p| p.mixture.as_ref().expect("batchable").share.iter().copied())
                    .collect();
                buf.write_blocks(q, &share, &lattice_blocks(d, b))?;
                let second = Coefficients::from_omega(&m.omega)?;
                self.coef.write(q, &first.mixture(&second))?;
            }
            (None, None) => self.coef.write(q, &first.to_f32())?,
            _ => unreachable!("reset() rebuilds a stepper whose material count changed"),
        }
        let params: Vec<LbParams> = problems.iter().map(|p| lb_params(d, &p.boundary)).collect();
        self.params.write(q, &params)?;
        self.bc = problems
            .iter()
            .map(|p| *p.boundary.values().expect("fixed"))
            .collect();
        let n = d.nodes();
        let mut start = Vec::with_capacity(b * Q * n);
        self.kept.clear();
        for p in problems {
            let f = p.initial();
            self.kept
                .push(p.kept_direction().map(|j| f[j * n..(j + 1) * n].to_vec()));
            start.extend_from_slice(&f);
        }
        self.a.write_blocks(q, &start, &lattice_blocks(d, b * Q))?;
        self.steps = 0;
        Ok(())
    }

    /// Member `m`'s kept start field (see `kept`); taken, so a second call returns None.
    pub fn kept_start(&mut self, m: usize) -> Option<Vec<f32>> {
        self.kept.get_mut(m).and_then(Option::take)
    }

    /// Starts over on a new batch of as many members of the same kind; `false` if this
    /// stepper cannot take it.
    pub fn reset_batch(&mut self, problems: &[Problem]) -> Result<bool> {
        // batchable(p, p) holds only for a fixed boundary.
        let p = &problems[0];
        let fits = problems.len() == self.members
            && p.dims == self.dims
            && p.mixture.is_some() == self.share.is_some()
            && p.boundary.ground().is_some() == self.ground.is_some()
            && problems.iter().all(|q| batchable(p, q));
        if fits {
            self.load(problems)?;
        }
        Ok(fits)
    }

    pub fn members(&self) -> usize {
        self.members
    }

    fn launch(&mut self, sample: Option<usize>) -> Result<()> {
        let (mut global, mut local) = lane_range(self.dims, self.local);
        global[2] *= self.members;
        if self.shape == StepShape::Nodes {
            // Every lane a work-item: the same nodes, padding lanes included.
            global[0] *= LANES;
            local[0] *= LANES;
        }
        let odd = self.steps % 2 == 1;
        let rho_first = sample.map(|f| f as u32).unwrap_or(u32::MAX);
        CollisionArgs {
            nu: &self.nu,
            share: self.share.as_ref(),
            coef: &self.coef,
            params: &self.params,
            rho: &self.rho_padded,
            rho_first,
        }
        .set(Launch::new(if odd { &self.odd } else { &self.even }).buf("a", &self.a))
        .run_local(&self.queue, &global, &local)?;
        if odd {
            // The holds first: the ground reads what held side nodes sent it.
            let (d, b) = (self.dims, self.members);
            enqueue_faces(&self.queue, &self.hold, &self.a, &self.params, d, b)?;
            if let Some(g) = &self.ground {
                Launch::new(g)
                    .buf("a", &self.a)
                    .buf("p", &self.params)
                    .run(&self.queue, &[d.nx - 2, d.ny - 2, b])?;
            }
        }
        self.steps += 1;
        Ok(())
    }

    /// Sets boundary nodes of each member's compact density to their held sum.
    fn hold_density(&self, rho: &mut [f32], first: usize) {
        for (r, bc) in rho.chunks_exact_mut(self.dims.nodes()).zip(&self.bc) {
            let held: f32 = bc[first..].iter().sum();
            for_each_boundary_node(self.dims, |k| r[k] = held);
        }
    }
}

/// Whether `b` can step in one batch with `a`: equal dims, the same optics (one collision
/// table), the same second material, fixed boundaries of the same kind (a ground or not).
pub fn batchable(a: &Problem, b: &Problem) -> bool {
    let omega = |p: &Problem| p.omega.m.map(|r| r.map(f64::to_bits));
    let second = |p: &Problem| {
        p.mixture
            .as_ref()
            .map(|m| m.omega.m.map(|r| r.map(f64::to_bits)))
    };
    a.dims == b.dims
        && a.omega.transport == b.omega.transport
        && omega(a) == omega(b)
        && second(a) == second(b)
        && a.boundary.values().is_some()
        && b.boundary.values().is_some()
        && a.boundary.ground().is_some() == b.boundary.ground().is_some()
}

impl Stepper for InPlaceStepper {
    fn step(&mut self, steps: usize) -> Result<()> {
        for _ in 0..steps {
            self.launch(None)?;
        }
        self.queue.flush().map_err(cl_err("flushing lb_aa steps"))
    }

    fn step_and_sample(&mut self, steps: usize, first: usize) -> Result<Vec<f32>> {
        assert!(steps >= 1);
        for k in 0..steps {
            self.launch((k + 1 == steps).then_some(first))?;
        }
        let mut rho = self
            .rho_padded
            .read_blocks(&self.queue, &lattice_blocks(self.dims, self.members))?;
        // The sampling step was odd if the count is even now: boundary sums are meaningless.
        if self.steps.is_multiple_of(2) {
            self.hold_density(&mut rho, first);
        }
        Ok(rho)
    }

    fn density(&mut self, first: usize) -> Result<Vec<f32>> {
        let (d, b) = (self.dims, self.members);
        let (kernel, global) = match self.steps % 2 == 1 {
            true => (&self.density_odd, [d.nx, d.ny, d.nz * b]),
            false => (&self.density_even, density_range(d, b)),
        };
        let first = first as u32;
        Launch::new(kernel)
            .buf(kernel.sig.args[0].0, &self.a)
            .buf("rho", &self.rho)
            .buf("p", &self.params)
            .scalar("first", &first)
            .run(&self.queue, &global)?;
        self.rho.read(&self.queue)
    }

    fn state(&mut self) -> Result<Vec<f32>> {
        let d = self.dims;
        if self.steps.is_multiple_of(2) {
            return self
                .a
                .read_blocks(&self.queue, &lattice_blocks(d, self.members * Q));
        }
        // After an odd count, f_i(r) sits at (opp i, r - c_i): gather on the host (tests only).
        let raw = self.a.read(&self.queue)?;
        let (n, s) = (d.nodes(), d.padded_nodes());
        let mut f = vec![0.0f32; self.members * Q * n];
        for (m, bc) in self.bc.iter().enumerate() {
            let (f, raw) = (&mut f[m * Q * n..], &raw[m * Q * s..]);
            for k in 0..n {
                let [x, y, z] = d.coords(k);
                for i in 0..Q {
                    f[i * n + k] = if d.is_boundary(x, y, z) {
                        bc[i]
                    } else {
                        let c = C[i];
                        let src = d.padded_index(
                            (x as i64 - c[0] as i64) as usize,
                            (y as i64 - c[1] as i64) as usize,
                            (z as i64 - c[2] as i64) as usize,
                        );
                        raw[OPP[i] * s + src]
                    };
                }
            }
        }
        Ok(f)
    }

    fn steps_taken(&self) -> usize {
        self.steps
    }

    fn reset(&mut self, problem: &Problem) -> Result<bool> {
        self.reset_batch(std::slice::from_ref(problem))
    }

    fn finish(&mut self) -> Result<()> {
        self.queue.finish().map_err(cl_err("waiting for the queue"))
    }
}
