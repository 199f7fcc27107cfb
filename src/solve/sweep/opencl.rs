//! The OpenCL back-end of the sweep (kernels/lb_sweep.cl): state and sources on the device,
//! one source launch, one line launch per moving direction and the ground's reflection per
//! pass; the convergence check reduces on the device, so only two floats per row come back.

use opencl3::command_queue::CommandQueue;
use rayon::prelude::*;

use super::lines::{device_groups, lines, still_axis};
use super::signatures::*;
use super::{Change, Sweeper};
use crate::cl::buffer::DeviceBuffer;
use crate::cl::kernel::{checked_kernel, CheckedKernel, Launch};
use crate::cl::shape::SweepShape;
use crate::cl::{cl_err, Runtime};
use crate::error::Result;
use crate::lattice::collision::{Coefficients, COUNT};
use crate::lattice::d3q19::{is_axial, C, Q};
use crate::lattice::grid::{ground_held, Boundary, Dims, LANES};
use crate::lattice::oblique::edge_density;
use crate::solve::layout::LbParams;
use crate::solve::opencl::{
    default_local, density_range, lane_range, lattice_blocks, lb_params, CollisionArgs, DENSITY,
    FLUX,
};
use crate::solve::problem::{Problem, Start};

pub struct ClSweeper {
    queue: CommandQueue,
    source: CheckedKernel,
    rows: CheckedKernel,
    lanes: CheckedKernel,
    planes: CheckedKernel,
    kernels: LineKernels,
    /// The device's compute units (how finely planes are tiled).
    units: usize,
    diagonals: CheckedKernel,
    /// The uncollided start's march (Start::Uncollided): planes, +-x rows, faces, ground.
    beam: [CheckedKernel; 4],
    ground: Option<CheckedKernel>,
    change: CheckedKernel,
    density: CheckedKernel,
    flux: CheckedKernel,
    dims: Dims,
    first: usize,
    f: DeviceBuffer<f32>,
    src: DeviceBuffer<f32>,
    nu: DeviceBuffer<f32>,
    /// The edge density of `nu` (lattice/oblique.rs), for the uncollided march.
    nu_edge: DeviceBuffer<f32>,
    /// What the ground's nodes hold at the start (lattice/grid.rs, ground_held).
    held: DeviceBuffer<f32>,
    share: Option<DeviceBuffer<f32>>,
    /// `1 + nu_i Omega_ii` for axial and edge directions.
    diag: [DeviceBuffer<f32>; 2],
    coef: DeviceBuffer<f32>,
    params: DeviceBuffer<LbParams>,
    /// Per direction (index 0 unused): group words, group count, lane step.
    lines: Vec<(DeviceBuffer<u32>, u32, u32)>,
    rho: DeviceBuffer<f32>,
    prev: DeviceBuffer<f32>,
    /// Density of the start state (for the scale of the scattered light).
    start: DeviceBuffer<f32>,
    /// Whether `change` has recorded the start density since the last load.
    started: bool,
    /// The start field of the direction the problem keeps (Start::Uncollided).
    kept: Option<Vec<f32>>,
    mask: DeviceBuffer<u8>,
    row_out: DeviceBuffer<f32>,
    compact: DeviceBuffer<f32>,
    /// The flux vector, [axis][node] (flux vectors' bakes).
    flux_out: DeviceBuffer<f32>,
    local: [usize; 3],
    /// Host staging copy of the state's device layout, kept between loads.
    staging: Vec<f32>,
    /// The density and wood share on the device (to skip re-uploading them).
    matter: Option<(Vec<f32>, Option<Vec<f32>>)>,
    /// The Omega entries the diagonals on the device were built from.
    diag_key: Option<[u64; 4]>,
}

/// How a sweep carries the directions along their lines on the device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineKernels {
    /// A work-item per group of [`LANES`] lines (`lb_sweep_rows`, `lb_sweep_lanes`): wide
    /// launches, for GPUs.
    Lines,
    /// Plane by plane (`lb_sweep_planes`) for every direction that moves along y or z, lanes
    /// for +-x: every access streams whole rows, for CPUs (2.4 x faster a pass on the
    /// catalpa's lattice).
    Planes,
}

impl LineKernels {
    /// Whether direction `i` goes plane by plane.
    pub fn by_planes(self, i: usize) -> bool {
        self == LineKernels::Planes && (C[i][1] != 0 || C[i][2] != 0)
    }
}

/// Most line ids a `lb_sweep_planes` work-item owns.
const PLANE_TILE: usize = 4;

/// Line ids per work-item and work-items for `ids` line ids on a device of `units` compute
/// units: up to [`PLANE_TILE`], fewer where that leaves under four work-items a unit (thin
/// lattices such as a forest's 18 layers, many-core CPUs).
fn plane_tiling(ids: usize, units: usize) -> (u32, usize) {
    let tile = (ids / (4 * units.max(1))).clamp(1, PLANE_TILE);
    (tile as u32, ids.div_ceil(tile))
}

/// How many line ids `lb_sweep_planes` covers for direction `i` (see the kernel).
fn plane_ids(d: Dims, i: usize, ground: bool) -> usize {
    let c = C[i];
    let mz = c[2] != 0;
    let (nm, nt) = if mz { (d.nz, d.ny) } else { (d.ny, d.nz) };
    let s = if mz { (c[1] * c[2]) as i64 } else { 0 };
    let lo = if mz && c[2] < 0 && ground { 0 } else { 1 };
    let hi = nm as i64 - 2;
    let (a, b) = (s * lo, s * hi);
    (nt as i64 - 2 - a.min(b) - (1 - a.max(b)) + 1).max(0) as usize
}

/// A launch of a pass: its kind (`source`, `sweep`, `ground`) and, for a sweep, the direction.
pub type Launched = (&'static str, usize);

/// Bitwise equality of two fields, as one memory compare (float `==` per element costs a
/// few milliseconds a solve on a 128^3 lattice); a field differing only by the sign of a zero
/// counts as changed and is uploaded again.
fn same_bits(a: &[f32], b: &[f32]) -> bool {
    bytemuck::cast_slice::<f32, u8>(a) == bytemuck::cast_slice::<f32, u8>(b)
}

/// What the diagonals depend on besides the matter: both materials' axial and edge entries
/// (the leaf's twice without wood), in the order `lb_sweep_diagonals` takes them.
fn diagonal_key(problem: &Problem) -> [u64; 4] {
    let m = &problem.omega.m;
    let second = problem.mixture.as_ref().map(|x| x.omega.m).unwrap_or(*m);
    [m[1][1], m[7][7], second[1][1], second[7][7]].map(f64::to_bits)
}

impl ClSweeper {
    /// A sweeper with the line kernels of the device's shape (cl::shape).
    pub fn new(rt: &Runtime, problem: &Problem) -> Result<Self> {
        let kernels = match rt.shapes.sweep {
            SweepShape::Planes => LineKernels::Planes,
            SweepShape::Lines => LineKernels::Lines,
        };
        Self::with_kernels(rt, problem, kernels)
    }

    pub fn with_kernels(rt: &Runtime, problem: &Problem, kernels: LineKernels) -> Result<Self> {
        let queue = rt.queue()?;
        let d = problem.dims;
        let ctx = &rt.context;
        let stride = d.padded_nodes();
        let mixed = problem.mixture.is_some();
        let [lx, ly] = default_local(d.nx, d.ny, rt.info.max_work_group_size.max(1));
        let mut lines_dev = vec![(DeviceBuffer::new(ctx, 1)?, 0, 0)];
        for i in 1..Q {
            let (w, step) = match kernels.by_planes(i) {
                true => (Vec::new(), 0),
                false => device_groups(d, i, &lines(d, i, &problem.boundary)),
            };
            let mut buf = DeviceBuffer::new(ctx, w.len().max(1))?;
            if !w.is_empty() {
                buf.write(&queue, &w)?;
            }
            let per = if still_axis(i) == 0 { 2 } else { 3 };
            lines_dev.push((buf, (w.len() / per) as u32, step as u32));
        }
        let mut s = ClSweeper {
            source: checked_kernel(&rt.program, if mixed { &SOURCE_MIXED } else { &SOURCE })?,
            rows: checked_kernel(&rt.program, &ROWS)?,
            lanes: checked_kernel(&rt.program, &LANES_SIG)?,
            planes: checked_kernel(&rt.program, &PLANES)?,
            kernels,
            units: rt.info.compute_units.max(1) as usize,
            diagonals: checked_kernel(&rt.program, &DIAGONALS)?,
            beam: [
                checked_kernel(&rt.program, &BEAM_PLANES)?,
                checked_kernel(&rt.program, &BEAM_X)?,
                checked_kernel(&rt.program, &BEAM_START)?,
                checked_kernel(&rt.program, &BEAM_GROUND)?,
            ],
            ground: match problem.boundary.ground() {
                Some(_) => Some(checked_kernel(&rt.program, &GROUND)?),
                None => None,
            },
            change: checked_kernel(&rt.program, &CHANGE)?,
            density: checked_kernel(&rt.program, &DENSITY)?,
            flux: checked_kernel(&rt.program, &FLUX)?,
            dims: d,
            first: problem.first_sampled_direction(),
            f: DeviceBuffer::new(ctx, Q * stride)?,
            src: DeviceBuffer::new(ctx, Q * stride)?,
            nu: DeviceBuffer::new(ctx, stride)?,
            nu_edge: DeviceBuffer::new(ctx, stride)?,
            held: DeviceBuffer::new(ctx, Q)?,
            share: match mixed {
                true => Some(DeviceBuffer::new(ctx, stride)?),
                false => None,
            },
            diag: [
                DeviceBuffer::new(ctx, stride)?,
                DeviceBuffer::new(ctx, stride)?,
            ],
            coef: DeviceBuffer::new(ctx, if mixed { 2 * COUNT } else { COUNT })?,
            params: DeviceBuffer::new(ctx, 1)?,
            lines: lines_dev,
            rho: DeviceBuffer::new(ctx, stride)?,
            prev: DeviceBuffer::new(ctx, stride)?,
            start: DeviceBuffer::new(ctx, stride)?,
            started: false,
            kept: None,
            mask: DeviceBuffer::new(ctx, stride)?,
            row_out: DeviceBuffer::new(ctx, 3 * d.ny * d.nz)?,
            compact: DeviceBuffer::new(ctx, d.nodes())?,
            flux_out: DeviceBuffer::new(ctx, 3 * d.nodes())?,
            local: [lx, ly, 1],
            staging: Vec::new(),
            matter: None,
            diag_key: None,
            queue,
        };
        s.clear()?;
        s.load(problem)?;
        Ok(s)
    }

    /// Zeros in the buffers no load writes whole: the sources (every real node is written by
    /// the source launch before a line reads it, the ghosts never) and the densities. Loads
    /// write the others whole, padding included.
    fn clear(&mut self) -> Result<()> {
        let (q, stride) = (&self.queue, self.dims.padded_nodes());
        let zeros = vec![0.0f32; Q * stride];
        self.src.write(q, &zeros)?;
        for b in [&mut self.rho, &mut self.prev, &mut self.start] {
            b.write(q, &zeros[..stride])?;
        }
        Ok(())
    }

    fn load(&mut self, problem: &Problem) -> Result<()> {
        let d = self.dims;
        let (q, one) = (&self.queue, lattice_blocks(d, 1));
        self.params.write(q, &[lb_params(d, &problem.boundary)])?;
        // The matter (density, wood share, sampled region) is the same for every solve of one
        // bake; the diagonals change with the optics.
        let share = problem.mixture.as_ref().map(|m| &m.share);
        let same_matter = self.matter.as_ref().is_some_and(|(nu, sh)| {
            same_bits(nu, &problem.nu)
                && match (sh, share) {
                    (Some(a), Some(b)) => same_bits(a, b),
                    (a, b) => a.is_none() && b.is_none(),
                }
        });
        if !same_matter {
            self.nu.write_blocks(q, &problem.nu, &one)?;
            let edge: Vec<f32> = problem.nu.par_iter().map(|&v| edge_density(v)).collect();
            self.nu_edge.write_blocks(q, &edge, &one)?;
            if let (Some(buf), Some(sh)) = (&mut self.share, share) {
                buf.write_blocks(q, sh, &one)?;
            }
            let mask: Vec<u8> = match problem.sampled_region() {
                Some(m) => m.iter().map(|&v| v as u8).collect(),
                None => vec![1; d.nodes()],
            };
            self.mask.write_blocks(q, &mask, &one)?;
            self.matter = Some((problem.nu.clone(), share.cloned()));
        }
        let key = diagonal_key(problem);
        if !same_matter || self.diag_key != Some(key) {
            // On the device: the bands of a bake alternate, and the host's f64 version
            // (`diagonals`, the reference's) cost more than a pass's line launch each time.
            let k = key.map(|b| f64::from_bits(b) as f32);
            let [axial, edge] = &self.diag;
            Launch::new(&self.diagonals)
                .buf("nu", &self.nu)
                .buf("nu_edge", &self.nu_edge)
                .buf("share", self.share.as_ref().unwrap_or(&self.nu))
                .buf("axial", axial)
                .buf("edge", edge)
                .scalar("k", &k)
                .scalar("mixed", &u32::from(self.share.is_some()))
                .run(q, &[d.padded_nodes()])?;
            self.diag_key = Some(key);
        }
        let first = Coefficients::from_omega(&problem.omega)?;
        match (&problem.mixture, &self.share) {
            (Some(m), Some(_)) => {
                let second = Coefficients::from_omega(&m.omega)?;
                self.coef.write(q, &first.mixture(&second))?;
            }
            (None, None) => self.coef.write(q, &first.to_f32())?,
            _ => unreachable!("reset() rebuilds a sweeper whose material count changed"),
        }
        self.kept = match &problem.start {
            Start::State(f) => {
                let blocks = lattice_blocks(d, Q);
                self.f
                    .write_blocks_staged(&self.queue, f, &blocks, &mut self.staging)?;
                None
            }
            Start::Uncollided { sigma_t, keep } => {
                self.march_beams(&problem.boundary, *sigma_t as f32)?;
                match keep {
                    // Direction j's field is the block j lattices of storage along z on.
                    Some(j) => {
                        let mut b = lattice_blocks(d, 1);
                        b.origin[2] += j * d.padded()[2];
                        Some(self.f.read_blocks(&self.queue, &b)?)
                    }
                    None => None,
                }
            }
        };
        self.first = problem.first_sampled_direction();
        self.started = false;
        Ok(())
    }

    /// The uncollided start on the device, as solve/uncollided.rs builds it on the host: held
    /// faces (the ground's nodes dark), one march per direction with a held value, then the
    /// ground's held values. Planes for every device (at most 18 launches a solve).
    fn march_beams(&mut self, boundary: &Boundary, sigma_t: f32) -> Result<()> {
        let (d, q, units) = (self.dims, &self.queue, self.units);
        let [planes, xrows, start, ground] = &self.beam;
        Launch::new(start)
            .buf("f", &self.f)
            .buf("p", &self.params)
            .run(q, &[d.padded_nodes().div_ceil(LANES)])?;
        let bc = boundary.values().expect("a sweep has a fixed boundary");
        for i in (1..Q).filter(|&i| bc[i] != 0.0) {
            let dens = if is_axial(i) { &self.nu } else { &self.nu_edge };
            let dir = i as u32;
            let along_x = C[i][1] == 0 && C[i][2] == 0;
            // Rows along +-x; planes otherwise, the ground's nodes dark (no beam leaves them).
            let (kernel, global, tile) = match along_x {
                true => (
                    xrows,
                    vec![d.ny.saturating_sub(2), d.nz.saturating_sub(2)],
                    0,
                ),
                false => {
                    let (tile, groups) = plane_tiling(plane_ids(d, i, false), units);
                    (planes, vec![groups], tile)
                }
            };
            if d.nx < 3 || global.contains(&0) {
                continue;
            }
            let run = Launch::new(kernel)
                .buf("f", &self.f)
                .buf("dens", dens)
                .scalar("sigma_t", &sigma_t)
                .scalar("i", &dir);
            let run = match along_x {
                true => run,
                false => run.scalar("tile", &tile).scalar("ground_lo", &0u32),
            };
            run.buf("p", &self.params).run(q, &global)?;
        }
        if let (Some(held), true) = (ground_held(boundary), d.nx > 2 && d.ny > 2) {
            self.held.write(q, &held)?;
            Launch::new(ground)
                .buf("f", &self.f)
                .buf("held", &self.held)
                .buf("p", &self.params)
                .run(q, &[d.nx - 2, d.ny - 2])?;
        }
        Ok(())
    }

    fn sweep(&self, i: usize) -> Result<()> {
        let dir = i as u32;
        let diag = &self.diag[if is_axial(i) { 0 } else { 1 }];
        if self.kernels.by_planes(i) {
            let ground = self.ground.is_some();
            let (tile, groups) = plane_tiling(plane_ids(self.dims, i, ground), self.units);
            if groups == 0 {
                return Ok(());
            }
            return Launch::new(&self.planes)
                .buf("f", &self.f)
                .buf("src", &self.src)
                .buf("diag", diag)
                .scalar("i", &dir)
                .scalar("tile", &tile)
                .scalar("ground_lo", &u32::from(ground))
                .buf("p", &self.params)
                .run(&self.queue, &[groups]);
        }
        let (words, count, step) = &self.lines[i];
        if *count == 0 {
            return Ok(());
        }
        let rows = still_axis(i) == 0;
        let run = Launch::new(if rows { &self.rows } else { &self.lanes })
            .buf("f", &self.f)
            .buf("src", &self.src)
            .buf("diag", diag)
            .buf("lines", words)
            .scalar("count", count)
            .scalar("i", &dir);
        if rows {
            let groups = self.dims.nx.div_ceil(LANES);
            run.buf("p", &self.params)
                .run(&self.queue, &[groups, *count as usize])
        } else {
            run.scalar("lane_step", step)
                .buf("p", &self.params)
                .run(&self.queue, &[*count as usize])
        }
    }
}

impl ClSweeper {
    /// One pass; after each launch `mark` is told what it was (`("sweep", i)` for direction
    /// i), so [`ClSweeper::timed_pass`] can time them.
    fn run_pass(
        &mut self,
        mark: &mut dyn FnMut(&CommandQueue, Launched) -> Result<()>,
    ) -> Result<()> {
        let (global, local) = lane_range(self.dims, self.local);
        let first = self.first as u32;
        CollisionArgs {
            nu: &self.nu,
            share: self.share.as_ref(),
            coef: &self.coef,
            params: &self.params,
            rho: &self.rho,
            rho_first: first,
        }
        .set(
            Launch::new(&self.source)
                .buf("f", &self.f)
                .buf("src", &self.src),
        )
        .run_local(&self.queue, &global, &local)?;
        mark(&self.queue, ("source", 0))?;
        for i in (1..Q).filter(|&i| C[i][2] < 0) {
            self.sweep(i)?;
            mark(&self.queue, ("sweep", i))?;
        }
        if let Some(g) = &self.ground {
            let d = self.dims;
            Launch::new(g)
                .buf("f", &self.f)
                .buf("p", &self.params)
                .run(&self.queue, &[d.nx - 2, d.ny - 2])?;
            mark(&self.queue, ("ground", 0))?;
        }
        for i in (1..Q).filter(|&i| C[i][2] >= 0) {
            self.sweep(i)?;
            mark(&self.queue, ("sweep", i))?;
        }
        self.queue.flush().map_err(cl_err("flushing lb_sweep"))
    }

    /// The line kernels this sweeper runs.
    pub fn kernels(&self) -> LineKernels {
        self.kernels
    }

    /// One pass with the queue drained after every launch: seconds per launch, in order
    /// (benches/bake.rs prints them).
    pub fn timed_pass(&mut self) -> Result<Vec<(Launched, f64)>> {
        let mut times = Vec::new();
        self.queue
            .finish()
            .map_err(cl_err("waiting for the queue"))?;
        let mut t = std::time::Instant::now();
        self.run_pass(&mut |q, what| {
            q.finish().map_err(cl_err("waiting for the queue"))?;
            times.push((what, t.elapsed().as_secs_f64()));
            t = std::time::Instant::now();
            Ok(())
        })?;
        Ok(times)
    }
}

impl Sweeper for ClSweeper {
    fn pass(&mut self) -> Result<()> {
        self.run_pass(&mut |_, _| Ok(()))
    }

    fn change(&mut self) -> Result<Change> {
        let d = self.dims;
        let first = u32::from(!self.started);
        Launch::new(&self.change)
            .buf("rho", &self.rho)
            .buf("prev", &self.prev)
            .buf("start", &self.start)
            .buf("mask", &self.mask)
            .buf("out", &self.row_out)
            .buf("p", &self.params)
            .scalar("first", &first)
            .run(&self.queue, &[d.ny, d.nz])?;
        self.started = true;
        let rows = self.row_out.read(&self.queue)?;
        Ok(rows.chunks_exact(3).fold(Change::default(), |c, r| Change {
            diff: c.diff.max(r[0] as f64),
            scale: c.scale.max(r[1] as f64),
            scattered: c.scattered.max(r[2] as f64),
        }))
    }

    fn density(&mut self, first: usize) -> Result<Vec<f32>> {
        let first = first as u32;
        Launch::new(&self.density)
            .buf("f", &self.f)
            .buf("rho", &self.compact)
            .buf("p", &self.params)
            .scalar("first", &first)
            .run(&self.queue, &density_range(self.dims, 1))?;
        self.compact.read(&self.queue)
    }

    fn state(&mut self) -> Result<Vec<f32>> {
        self.f
            .read_blocks(&self.queue, &lattice_blocks(self.dims, Q))
    }

    fn flux(&mut self) -> Result<Vec<f32>> {
        Launch::new(&self.flux)
            .buf("f", &self.f)
            .buf("rho3", &self.flux_out)
            .buf("p", &self.params)
            .run(&self.queue, &density_range(self.dims, 1))?;
        self.flux_out.read(&self.queue)
    }

    fn kept_start(&mut self) -> Option<Vec<f32>> {
        self.kept.take()
    }

    fn reset(&mut self, problem: &Problem) -> Result<bool> {
        // Lines depend on the lattice and on whether the bottom is a ground.
        if problem.dims != self.dims
            || problem.mixture.is_some() != self.share.is_some()
            || problem.boundary.ground().is_some() != self.ground.is_some()
            || problem.boundary.values().is_none()
        {
            return Ok(false);
        }
        self.load(problem)?;
        Ok(true)
    }

    fn finish(&mut self) -> Result<()> {
        self.queue.finish().map_err(cl_err("waiting for the queue"))
    }
}
