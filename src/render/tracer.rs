//! The trace kernels (kernels/trace.cl) on the device: closest hits for camera rays and any
//! hits for shadow rays, over the buffers of an [`Accel`]. Rays and hits are SoA batches whose
//! length is a multiple of 8: in the CPU shape each work-item traces one packet of 8
//! neighbouring rays, in the GPU shape one ray (kernels/trace1.cl). A path tracer can reuse it
//! as is.

use std::sync::Arc;

use glam::Vec3A;
use opencl3::command_queue::CommandQueue;

use crate::accel::layout::*;
use crate::accel::layout::{HITS_F, HITS_U, RAYS};
use crate::accel::Accel;
use crate::cl::buffer::DeviceBuffer;
use crate::cl::kernel::{checked_kernel, CheckedKernel, KernelSig, Launch};
use crate::cl::shape::TraceShape;
use crate::cl::Runtime;
use crate::error::Result;

pub const LANES: usize = 8;

/// Work-group sizes of the render kernels (`Launch::run_spread`): 8 packets (64 rays) for the
/// trace kernels, 64 samples for those run per ray or sample. Small groups let PoCL's threads
/// share out a tile's uneven work: the closest-hit kernel over one 512 x 512 frame took
/// 0.028-0.033 s in PoCL's own 8 groups of 4,096 packets, 0.020 s in groups of 8 or 32.
pub const PACKETS_PER_GROUP: usize = 8;
pub const SAMPLES_PER_GROUP: usize = 64;

/// A trace kernel's signature: the shared arguments, then its outputs.
macro_rules! trace_sig {
    ($name:expr, $($out:expr),+) => {
        KernelSig {
            name: $name,
            args: &[
                ("rays", "float*"),
                ("n", "uint"),
                ("nodes", "RtNode*"),
                ("wide", "RtWide*"),
                ("tris", "RtTri*"),
                ("attrs", "RtTriAttr*"),
                ("mats", "RtMaterial*"),
                ("texels", "uint*"),
                ("insts", "RtInstance*"),
                ("sc", "RtScene*"),
                $($out),+
            ],
        }
    };
}
pub(crate) use trace_sig;

const CLOSEST: KernelSig = trace_sig!("rt_closest", ("hit_f", "float*"), ("hit_u", "uint*"));
const OCCLUDED: KernelSig = trace_sig!("rt_occluded", ("occluded", "uint*"));
const COUNT: KernelSig = trace_sig!("rt_trace_count", ("anyhit", "uint"), ("counts", "uint*"));
/// The GPU shape's (kernels/trace1.cl): one ray per work-item.
const CLOSEST1: KernelSig = trace_sig!("rt_closest1", ("hit_f", "float*"), ("hit_u", "uint*"));
const OCCLUDED1: KernelSig = trace_sig!("rt_occluded1", ("occluded", "uint*"));

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[&CLOSEST, &OCCLUDED, &COUNT, &CLOSEST1, &OCCLUDED1];

/// What the counting kernel measured over a batch: sums of [`TRACE_COUNTERS`] over its packets.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TraceCounts {
    pub sums: [u64; TRACE_COUNTERS.len()],
    pub packets: u64,
}

impl TraceCounts {
    /// Counter `name` (an RT_C_* name) per active ray.
    pub fn per_ray(&self, name: &str) -> f64 {
        let rays = self.sums[TRACE_COUNTERS.len() - 1].max(1) as f64;
        self.get(name) as f64 / rays
    }

    /// Counter `name` per packet of 8 rays.
    pub fn per_packet(&self, name: &str) -> f64 {
        self.get(name) as f64 / self.packets.max(1) as f64
    }

    /// The share of lanes that hit a child box where a node of `level` ("TLAS" or "BLAS") is
    /// visited.
    pub fn lane_share(&self, level: &str) -> f64 {
        let lanes = self.get(&format!("RT_C_{level}_LANES")) as f64;
        lanes / (8.0 * self.get(&format!("RT_C_{level}_NODES")).max(1) as f64)
    }

    /// One line: per packet, TLAS nodes (lanes active), instance boxes tested and entered, BLAS
    /// nodes (lanes active) and triangle tests.
    pub fn summary(&self) -> String {
        format!(
            "{:.1} TLAS nodes ({:.0} % lanes), {:.1} instance boxes, {:.1} entered, {:.1} BLAS nodes ({:.0} % lanes), {:.1} triangle tests per packet of 8",
            self.per_packet("RT_C_TLAS_NODES"),
            100.0 * self.lane_share("TLAS"),
            self.per_packet("RT_C_INST_TESTS"),
            self.per_packet("RT_C_INST_ENTERED"),
            self.per_packet("RT_C_BLAS_NODES"),
            100.0 * self.lane_share("BLAS"),
            self.per_packet("RT_C_TRIS"),
        )
    }

    pub fn get(&self, name: &str) -> u64 {
        let k = TRACE_COUNTERS
            .iter()
            .position(|(n, _)| *n == name)
            .expect("a TRACE_COUNTERS name");
        self.sums[k]
    }
}

/// Rays in the kernels' SoA layout (accel::layout::RAYS): `data[c * n + i]`, c = RAY_OX .. RAY_TMAX.
#[derive(Clone, Debug)]
pub struct RayBatch {
    pub n: usize,
    pub data: Vec<f32>,
}

impl RayBatch {
    /// `count` inactive rays (tmax = 0), padded to a multiple of 8.
    pub fn new(count: usize) -> Self {
        let n = count.div_ceil(LANES).max(1) * LANES;
        RayBatch {
            n,
            data: vec![0.0; RAYS.len(n)],
        }
    }

    pub fn set(&mut self, i: usize, o: Vec3A, d: Vec3A, tmax: f32) {
        write_ray(&mut self.data, self.n, i, o.to_array(), d.to_array(), tmax);
    }

    pub fn get(&self, i: usize) -> (Vec3A, Vec3A, f32) {
        let n = self.n;
        let c = |k: usize| self.data[k * n + i];
        (
            Vec3A::new(c(RAY_OX), c(RAY_OY), c(RAY_OZ)),
            Vec3A::new(c(RAY_DX), c(RAY_DY), c(RAY_DZ)),
            c(RAY_TMAX),
        )
    }
}

/// Closest hits as the kernel reports them.
#[derive(Clone, Debug)]
pub struct Hits {
    pub t: Vec<f32>,
    pub u: Vec<f32>,
    pub v: Vec<f32>,
    /// Index into `Accel::instances` (TLAS order), or reference::GROUND / MISS.
    pub inst: Vec<u32>,
    /// Triangle in the flat BVH-order buffers.
    pub prim: Vec<u32>,
}

pub struct Tracer {
    pub queue: CommandQueue,
    closest: CheckedKernel,
    occluded: CheckedKernel,
    closest1: CheckedKernel,
    occluded1: CheckedKernel,
    /// Packets of 8 rays per work-item or one ray per work-item: the runtime's choice
    /// (cl::shape), which [`Tracer::set_shape`] may override.
    pub shape: TraceShape,
    pub nodes: DeviceBuffer<RtNode>,
    pub wide: DeviceBuffer<RtWide>,
    pub tris: DeviceBuffer<RtTri>,
    pub attrs: DeviceBuffer<RtTriAttr>,
    pub mats: DeviceBuffer<RtMaterial>,
    pub texels: DeviceBuffer<u32>,
    pub insts: DeviceBuffer<RtInstance>,
    pub scene: DeviceBuffer<RtScene>,
    /// The runtime the buffers and kernels belong to.
    pub rt: Arc<Runtime>,
}

impl Tracer {
    pub fn new(rt: &Arc<Runtime>, a: &Accel) -> Result<Self> {
        let queue = rt.queue()?;
        let ctx = &rt.context;
        let texels = if a.texels.is_empty() {
            vec![0u32]
        } else {
            a.texels.clone()
        };
        Ok(Tracer {
            closest: checked_kernel(&rt.program, &CLOSEST)?,
            occluded: checked_kernel(&rt.program, &OCCLUDED)?,
            closest1: checked_kernel(&rt.program, &CLOSEST1)?,
            occluded1: checked_kernel(&rt.program, &OCCLUDED1)?,
            shape: rt.shapes.trace,
            nodes: DeviceBuffer::from_slice(ctx, &queue, &a.nodes)?,
            wide: DeviceBuffer::from_slice(ctx, &queue, &a.wide)?,
            tris: DeviceBuffer::from_slice(ctx, &queue, &a.tris)?,
            attrs: DeviceBuffer::from_slice(ctx, &queue, &a.attrs)?,
            mats: DeviceBuffer::from_slice(ctx, &queue, &a.materials)?,
            texels: DeviceBuffer::from_slice(ctx, &queue, &texels)?,
            insts: DeviceBuffer::from_slice(ctx, &queue, &a.instances)?,
            scene: DeviceBuffer::from_slice(ctx, &queue, &[a.scene])?,
            queue,
            rt: rt.clone(),
        })
    }

    /// A trace kernel with its common arguments (RT_TRACE_ARGS) set.
    pub(crate) fn trace_args<'a>(
        &'a self,
        kernel: &'a CheckedKernel,
        rays: &'a DeviceBuffer<f32>,
        n: &'a u32,
    ) -> Launch<'a> {
        Launch::new(kernel)
            .buf("rays", rays)
            .scalar("n", n)
            .buf("nodes", &self.nodes)
            .buf("wide", &self.wide)
            .buf("tris", &self.tris)
            .buf("attrs", &self.attrs)
            .buf("mats", &self.mats)
            .buf("texels", &self.texels)
            .buf("insts", &self.insts)
            .buf("sc", &self.scene)
    }

    fn launch(
        &self,
        kernel: &CheckedKernel,
        rays: &DeviceBuffer<f32>,
        n: usize,
        outs: &[(&str, &DeviceBuffer<f32>)],
        outs_u: &[(&str, &DeviceBuffer<u32>)],
    ) -> Result<()> {
        let n32 = n as u32;
        let mut k = self.trace_args(kernel, rays, &n32);
        for (name, o) in outs {
            k = k.buf(name, o);
        }
        for (name, o) in outs_u {
            k = k.buf(name, o);
        }
        let (items, group) = self.spread(n);
        k.run_spread(&self.queue, items, group)
    }

    /// Work-items and group size of a trace kernel over `n` rays in the current shape.
    pub fn spread(&self, n: usize) -> (usize, usize) {
        match self.shape {
            TraceShape::Packets => (n / LANES, PACKETS_PER_GROUP),
            TraceShape::Rays => (n, self.rt.shapes.ray_group),
        }
    }

    /// Traces in `shape` from now on (tests compare the two shapes on one device).
    pub fn set_shape(&mut self, shape: TraceShape) {
        self.shape = shape;
    }

    /// The closest-hit and any-hit kernels of the current shape.
    fn kernels(&self) -> (&CheckedKernel, &CheckedKernel) {
        match self.shape {
            TraceShape::Packets => (&self.closest, &self.occluded),
            TraceShape::Rays => (&self.closest1, &self.occluded1),
        }
    }

    /// Enqueues closest-hit tracing of `n` device rays into device hit buffers (3 n floats,
    /// 2 n uints).
    pub fn enqueue_closest(
        &self,
        rays: &DeviceBuffer<f32>,
        n: usize,
        hit_f: &DeviceBuffer<f32>,
        hit_u: &DeviceBuffer<u32>,
    ) -> Result<()> {
        self.launch(
            self.kernels().0,
            rays,
            n,
            &[("hit_f", hit_f)],
            &[("hit_u", hit_u)],
        )
    }

    /// Enqueues any-hit tracing of `n` device rays into `occluded` (n uints, 1 = blocked).
    pub fn enqueue_occluded(
        &self,
        rays: &DeviceBuffer<f32>,
        n: usize,
        occluded: &DeviceBuffer<u32>,
    ) -> Result<()> {
        self.launch(self.kernels().1, rays, n, &[], &[("occluded", occluded)])
    }

    /// Closest hits of a host batch (blocking).
    pub fn closest(&self, rays: &RayBatch) -> Result<Hits> {
        let ctx = &self.rt.context;
        let rb = DeviceBuffer::from_slice(ctx, &self.queue, &rays.data)?;
        let (hf, hu) = (
            DeviceBuffer::new(ctx, HITS_F.len(rays.n))?,
            DeviceBuffer::new(ctx, HITS_U.len(rays.n))?,
        );
        self.enqueue_closest(&rb, rays.n, &hf, &hu)?;
        let (f, u) = (hf.read(&self.queue)?, hu.read(&self.queue)?);
        let n = rays.n;
        let field = |v: &[f32], k: usize| v[k * n..(k + 1) * n].to_vec();
        let word = |v: &[u32], k: usize| v[k * n..(k + 1) * n].to_vec();
        Ok(Hits {
            t: field(&f, HIT_T),
            u: field(&f, HIT_U),
            v: field(&f, HIT_V),
            inst: word(&u, HIT_INST),
            prim: word(&u, HIT_PRIM),
        })
    }

    /// The counting build's traversal statistics of a host batch, traced for closest hits or
    /// (`anyhit`) as shadow rays (blocking; for benchmarks and tests).
    pub fn count(&self, rays: &RayBatch, anyhit: bool) -> Result<TraceCounts> {
        let ctx = &self.rt.context;
        let rb = DeviceBuffer::from_slice(ctx, &self.queue, &rays.data)?;
        self.count_device(&rb, rays.n, anyhit)
    }

    /// [`Tracer::count`] of `n` device rays.
    pub fn count_device(
        &self,
        rays: &DeviceBuffer<f32>,
        n: usize,
        anyhit: bool,
    ) -> Result<TraceCounts> {
        let rt = &self.rt;
        let kernel = checked_kernel(&rt.program, &COUNT)?;
        let packets = n / LANES;
        let out = DeviceBuffer::<u32>::new(&rt.context, packets * TRACE_COUNTERS.len())?;
        let (n32, any32) = (n as u32, anyhit as u32);
        self.trace_args(&kernel, rays, &n32)
            .scalar("anyhit", &any32)
            .buf("counts", &out)
            .run_spread(&self.queue, packets, PACKETS_PER_GROUP)?;
        let mut c = TraceCounts {
            packets: packets as u64,
            ..Default::default()
        };
        for p in out.read(&self.queue)?.chunks(TRACE_COUNTERS.len()) {
            for (s, &v) in c.sums.iter_mut().zip(p) {
                *s += v as u64;
            }
        }
        Ok(c)
    }

    /// Occlusion of a host batch (blocking).
    pub fn occluded(&self, rays: &RayBatch) -> Result<Vec<bool>> {
        let ctx = &self.rt.context;
        let rb = DeviceBuffer::from_slice(ctx, &self.queue, &rays.data)?;
        let out = DeviceBuffer::new(ctx, rays.n)?;
        self.enqueue_occluded(&rb, rays.n, &out)?;
        Ok(out.read(&self.queue)?.into_iter().map(|v| v != 0).collect())
    }
}
