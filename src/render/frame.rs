//! One frame on the device, tile by tile: camera rays and their closest hits (render::primary,
//! kept from an earlier frame of the same camera where they can be), shadow rays toward the sun
//! and their any hits (left out with the sun below the horizon), then shading with the baked
//! lighting, and the samples averaged into the tile's pixels (kernels/camera.cl).

use std::cell::RefCell;
use std::sync::Arc;
use std::time::Instant;

use super::camera::{Camera, Tile};
use super::ground::GroundMap;
use super::layout::{RtBake, RtCoarse, RtFrame, RtLight, SHADE_CHANNELS};
use super::lighting::BakeSet;
use super::pixels::{Accumulator, Pixels};
use super::primary::KeptPrimary;
use super::spec::FrameSpec;
use super::tracer::{trace_sig, TraceCounts, Tracer, LANES, SAMPLES_PER_GROUP};
use crate::accel::layout::RAYS;
use crate::accel::Accel;
use crate::cl::buffer::DeviceBuffer;
use crate::cl::kernel::{checked_kernel, CheckedKernel, KernelSig, Launch};
use crate::cl::shape::TraceShape;
use crate::cl::{cl_err, Runtime};
use crate::error::Result;

const SHADOW: KernelSig = KernelSig {
    name: "rt_shadow_rays",
    args: &[
        ("rays", "float*"),
        ("n", "uint"),
        ("hit_f", "float*"),
        ("hit_u", "uint*"),
        ("tris", "RtTri*"),
        ("insts", "RtInstance*"),
        ("fr", "RtFrame*"),
        ("out", "float*"),
    ],
};
const SUN_OCCLUDED: KernelSig = trace_sig!(
    "rt_sun_occluded",
    ("hit_f", "float*"),
    ("hit_u", "uint*"),
    ("fr", "RtFrame*"),
    ("occluded", "uint*")
);
const SUN_OCCLUDED1: KernelSig = trace_sig!(
    "rt_sun_occluded1",
    ("hit_f", "float*"),
    ("hit_u", "uint*"),
    ("fr", "RtFrame*"),
    ("occluded", "uint*")
);
const SHADE: KernelSig = KernelSig {
    name: "rt_shade",
    args: &[
        ("rays", "float*"),
        ("n", "uint"),
        ("hit_f", "float*"),
        ("hit_u", "uint*"),
        ("occluded", "uint*"),
        ("tris", "RtTri*"),
        ("attrs", "RtTriAttr*"),
        ("mats", "RtMaterial*"),
        ("texels", "uint*"),
        ("insts", "RtInstance*"),
        ("fr", "RtFrame*"),
        ("lights", "RtLight*"),
        ("bakes", "RtBake*"),
        ("payload", "float*"),
        ("ctable", "uint*"),
        ("cvals", "uint*"),
        ("coarse", "RtCoarse*"),
        ("gpayload", "float*"),
        ("gcells", "uint*"),
        ("gitems", "uint*"),
        ("tw", "uint"),
        ("th", "uint"),
        ("spp", "uint"),
        ("out", "float*"),
    ],
};

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[&SHADOW, &SUN_OCCLUDED, &SUN_OCCLUDED1, &SHADE];

/// Seconds spent per stage, and rays traced.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timing {
    pub trace: f64,
    pub shade: f64,
    pub rays: u64,
    /// Camera rays whose hits were kept from an earlier frame (not traced again).
    pub kept: u64,
}

impl std::ops::AddAssign for Timing {
    fn add_assign(&mut self, o: Timing) {
        self.trace += o.trace;
        self.shade += o.shade;
        self.rays += o.rays;
        self.kept += o.kept;
    }
}

pub struct Renderer {
    pub tracer: Tracer,
    shadow: CheckedKernel,
    sun_occluded: CheckedKernel,
    sun_occluded1: CheckedKernel,
    shade: CheckedKernel,
    accumulate: Accumulator,
    bakes: DeviceBuffer<RtBake>,
    payload: DeviceBuffer<f32>,
    ctable: DeviceBuffer<u32>,
    cvals: DeviceBuffer<u32>,
    lights: DeviceBuffer<RtLight>,
    frame: DeviceBuffer<RtFrame>,
    coarse: DeviceBuffer<RtCoarse>,
    gpayload: DeviceBuffer<f32>,
    /// The ground map's cells and instance lists (render::ground).
    gcells: DeviceBuffer<u32>,
    gitems: DeviceBuffer<u32>,
    /// Camera rays and hits kept between frames (they do not depend on the sun).
    pub primary: KeptPrimary,
    scratch: RefCell<Option<Scratch>>,
}

/// A tile's occlusion, shaded samples and pixels, kept from tile to tile and
/// grown to the largest tile: fresh buffers for every tile cost page faults and clearing on
/// CPU devices.
struct Scratch {
    n: usize,
    occluded: DeviceBuffer<u32>,
    out: DeviceBuffer<f32>,
    /// Pixels (at most one a sample).
    px: DeviceBuffer<f32>,
}

impl Scratch {
    fn at_least<'a>(
        slot: &'a mut Option<Scratch>,
        ctx: &opencl3::context::Context,
        n: usize,
    ) -> Result<&'a mut Scratch> {
        if slot.as_ref().is_none_or(|s| s.n < n) {
            *slot = Some(Scratch {
                n,
                occluded: DeviceBuffer::new(ctx, n)?,
                out: DeviceBuffer::new(ctx, SHADE_CHANNELS * n)?,
                px: DeviceBuffer::new(ctx, SHADE_CHANNELS * n)?,
            });
        }
        Ok(slot.as_mut().expect("just set"))
    }
}

impl Renderer {
    /// `coarse`: the global grid's table and payload (empty when it is not used); `ground`:
    /// which instances' lattices lie over the ground (empty: none).
    pub fn new(
        rt: &Arc<Runtime>,
        accel: &Accel,
        set: &BakeSet,
        coarse: (&[RtCoarse], &[f32]),
        ground: &GroundMap,
    ) -> Result<Self> {
        let tracer = Tracer::new(rt, accel)?;
        let q = &tracer.queue;
        let ctx = &rt.context;
        // Buffers may not be empty: one unused entry when there is no global grid.
        let no_grid = [RtCoarse::default()];
        Ok(Renderer {
            shadow: checked_kernel(&rt.program, &SHADOW)?,
            sun_occluded: checked_kernel(&rt.program, &SUN_OCCLUDED)?,
            sun_occluded1: checked_kernel(&rt.program, &SUN_OCCLUDED1)?,
            shade: checked_kernel(&rt.program, &SHADE)?,
            accumulate: Accumulator::new(rt)?,
            bakes: DeviceBuffer::from_slice(ctx, q, &set.table)?,
            payload: DeviceBuffer::from_slice(ctx, q, &set.payload)?,
            ctable: DeviceBuffer::from_slice(ctx, q, &set.ctable)?,
            cvals: DeviceBuffer::from_slice(ctx, q, &set.cvalues)?,
            lights: DeviceBuffer::new(ctx, accel.instances.len().max(1))?,
            frame: DeviceBuffer::new(ctx, 1)?,
            coarse: DeviceBuffer::from_slice(
                ctx,
                q,
                if coarse.0.is_empty() {
                    &no_grid
                } else {
                    coarse.0
                },
            )?,
            gpayload: DeviceBuffer::from_slice(
                ctx,
                q,
                if coarse.1.is_empty() {
                    &[0.0]
                } else {
                    coarse.1
                },
            )?,
            gcells: DeviceBuffer::from_slice(ctx, q, nonempty(&ground.cells))?,
            gitems: DeviceBuffer::from_slice(ctx, q, nonempty(&ground.items))?,
            primary: KeptPrimary::new(rt, crate::budget::Budget::current()?.bytes / 4)?,
            scratch: RefCell::new(None),
            tracer,
        })
    }

    /// Replaces the bakes (same models, e.g. compressed differently).
    pub fn set_bakes(&mut self, set: &BakeSet) -> Result<()> {
        let rt = &self.tracer.rt;
        let q = &self.tracer.queue;
        self.bakes = DeviceBuffer::from_slice(&rt.context, q, &set.table)?;
        self.payload = DeviceBuffer::from_slice(&rt.context, q, &set.payload)?;
        self.ctable = DeviceBuffer::from_slice(&rt.context, q, &set.ctable)?;
        self.cvals = DeviceBuffer::from_slice(&rt.context, q, &set.cvalues)?;
        Ok(())
    }

    /// Sets the frame's sun, sky and per-instance lighting.
    pub fn set_frame(&mut self, frame: &RtFrame, lights: &[RtLight]) -> Result<()> {
        let q = &self.tracer.queue;
        self.frame.write(q, &[*frame])?;
        let mut l = lights.to_vec();
        l.resize(self.lights.len(), RtLight::default());
        self.lights.write(q, &l)
    }

    /// Enqueues the shadow rays of `n` camera rays' closest hits toward the frame's sun.
    fn shadow_rays(
        &self,
        rays: &DeviceBuffer<f32>,
        n: usize,
        hit_f: &DeviceBuffer<f32>,
        hit_u: &DeviceBuffer<u32>,
        shadow_rays: &DeviceBuffer<f32>,
    ) -> Result<()> {
        Launch::new(&self.shadow)
            .buf("rays", rays)
            .scalar("n", &(n as u32))
            .buf("hit_f", hit_f)
            .buf("hit_u", hit_u)
            .buf("tris", &self.tracer.tris)
            .buf("insts", &self.tracer.insts)
            .buf("fr", &self.frame)
            .buf("out", shadow_rays)
            .run_spread(&self.tracer.queue, n, SAMPLES_PER_GROUP)
    }

    /// Enqueues the occlusion toward the frame's sun of `n` camera rays' closest hits, the
    /// shadow rays made in the traversal kernel (they never reach memory).
    fn sun_occluded(
        &self,
        rays: &DeviceBuffer<f32>,
        n: usize,
        hit_f: &DeviceBuffer<f32>,
        hit_u: &DeviceBuffer<u32>,
        occluded: &DeviceBuffer<u32>,
    ) -> Result<()> {
        let t = &self.tracer;
        // Camera rays come in whole packets (camera::ray_count); the kernel does not check.
        assert_eq!(n % LANES, 0, "camera rays in whole packets");
        let n32 = n as u32;
        let kernel = match t.shape {
            TraceShape::Packets => &self.sun_occluded,
            TraceShape::Rays => &self.sun_occluded1,
        };
        let (items, group) = t.spread(n);
        t.trace_args(kernel, rays, &n32)
            .buf("hit_f", hit_f)
            .buf("hit_u", hit_u)
            .buf("fr", &self.frame)
            .buf("occluded", occluded)
            .run_spread(&t.queue, items, group)
    }

    /// `tile`'s sun occlusion as rendering computes it (fused) and as shadow rays written
    /// out and traced by the occlusion kernel give it (tests: the two must agree).
    pub fn sun_occlusion_both(
        &self,
        cam: &Camera,
        tile: Tile,
        f: &FrameSpec,
    ) -> Result<(Vec<u32>, Vec<u32>)> {
        let ctx = &self.tracer.rt.context;
        let (p, _) = self.primary.get(&self.tracer, cam, tile, f)?;
        let n = p.n;
        let (fused, separate) = (DeviceBuffer::new(ctx, n)?, DeviceBuffer::new(ctx, n)?);
        self.sun_occluded(&p.rays, n, &p.hit_f, &p.hit_u, &fused)?;
        let shadow_rays = DeviceBuffer::new(ctx, RAYS.len(n))?;
        self.shadow_rays(&p.rays, n, &p.hit_f, &p.hit_u, &shadow_rays)?;
        self.tracer.enqueue_occluded(&shadow_rays, n, &separate)?;
        let q = &self.tracer.queue;
        Ok((fused.read(q)?, separate.read(q)?))
    }

    /// The counting build's traversal statistics of `tile`'s camera rays and of their shadow
    /// rays (frame `f`, sun as last set by `set_frame`; benchmarks).
    pub fn count_tile(
        &self,
        cam: &Camera,
        tile: Tile,
        f: &FrameSpec,
    ) -> Result<(TraceCounts, TraceCounts)> {
        let (p, _) = self.primary.get(&self.tracer, cam, tile, f)?;
        let n = p.n;
        let camera = self.tracer.count_device(&p.rays, n, false)?;
        let mut shadow_rays = DeviceBuffer::new(&self.tracer.rt.context, RAYS.len(n))?;
        // rt_shadow_rays writes every element, but Oclgrind 21.10 reports a fresh buffer
        // allocated after kept ones as uninitialised when the counting kernel reads it; a
        // host write first settles it (docs/platform.md). Counting only: frames never write
        // shadow rays out.
        shadow_rays.fill(&self.tracer.queue, 0.0)?;
        self.shadow_rays(&p.rays, n, &p.hit_f, &p.hit_u, &shadow_rays)?;
        let shadow = self.tracer.count_device(&shadow_rays, n, true)?;
        Ok((camera, shadow))
    }

    /// Renders `tile` of frame `f` (sun and lighting as last set by `set_frame`).
    pub fn render_tile(
        &self,
        cam: &Camera,
        tile: Tile,
        f: &FrameSpec,
        sun_up: bool,
    ) -> Result<(Pixels, Timing)> {
        let mut px = Pixels::new(tile.w, tile.h);
        let tm = self.render_tile_into(cam, tile, f, sun_up, &mut px, (0, 0))?;
        Ok((px, tm))
    }

    /// Renders `tile` of frame `f` into `img` with its top-left pixel at `at`: read from the
    /// device in place, with no tile-sized copy in between.
    pub fn render_tile_into(
        &self,
        cam: &Camera,
        tile: Tile,
        f: &FrameSpec,
        sun_up: bool,
        img: &mut Pixels,
        at: (u32, u32),
    ) -> Result<Timing> {
        assert!(
            at.0 + tile.w <= img.w && at.1 + tile.h <= img.h,
            "tile outside the image"
        );
        let ctx = &self.tracer.rt.context;
        let q = &self.tracer.queue;
        let t0 = Instant::now();
        let (prim, traced_now) = self.primary.get(&self.tracer, cam, tile, f)?;
        let (n, rb, hit_f, hit_u) = (prim.n, &prim.rays, &prim.hit_f, &prim.hit_u);
        let mut scratch = self.scratch.borrow_mut();
        let s = Scratch::at_least(&mut scratch, ctx, n)?;
        let mut traced = if traced_now { n as u64 } else { 0 };
        if sun_up {
            self.sun_occluded(rb, n, hit_f, hit_u, &s.occluded)?;
            traced += n as u64;
        } else {
            s.occluded.fill(q, 1)?;
        }
        q.finish().map_err(cl_err("tracing"))?;
        let trace = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        Launch::new(&self.shade)
            .buf("rays", rb)
            .scalar("n", &(n as u32))
            .buf("hit_f", hit_f)
            .buf("hit_u", hit_u)
            .buf("occluded", &s.occluded)
            .buf("tris", &self.tracer.tris)
            .buf("attrs", &self.tracer.attrs)
            .buf("mats", &self.tracer.mats)
            .buf("texels", &self.tracer.texels)
            .buf("insts", &self.tracer.insts)
            .buf("fr", &self.frame)
            .buf("lights", &self.lights)
            .buf("bakes", &self.bakes)
            .buf("payload", &self.payload)
            .buf("ctable", &self.ctable)
            .buf("cvals", &self.cvals)
            .buf("coarse", &self.coarse)
            .buf("gpayload", &self.gpayload)
            .buf("gcells", &self.gcells)
            .buf("gitems", &self.gitems)
            .scalar("tw", &tile.w)
            .scalar("th", &tile.h)
            .scalar("spp", &f.spp)
            .buf("out", &s.out)
            .run_spread(q, n, SAMPLES_PER_GROUP)?;
        // At 1 spp shading writes each sample at its pixel; more are averaged.
        let pixels = if f.spp == 1 {
            &s.out
        } else {
            self.accumulate.enqueue(q, &s.out, n, tile, f.spp, &s.px)?;
            &s.px
        };
        let (row, pitch) = (
            tile.w as usize * SHADE_CHANNELS,
            img.w as usize * SHADE_CHANNELS,
        );
        let start = at.1 as usize * pitch + at.0 as usize * SHADE_CHANNELS;
        pixels.read_rows_into(q, (row, tile.h as usize), &mut img.data, start, pitch)?;
        let shade = t1.elapsed().as_secs_f64();
        Ok(Timing {
            trace,
            shade,
            rays: traced,
            kept: if traced_now { 0 } else { n as u64 },
        })
    }
}

/// `v`, or one unused zero: OpenCL buffers may not be empty.
fn nonempty(v: &[u32]) -> &[u32] {
    if v.is_empty() {
        &[0]
    } else {
        v
    }
}
