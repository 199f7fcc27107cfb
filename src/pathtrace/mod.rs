//! The reference path tracer (`forestcl reference`): unbiased Monte Carlo light transport over
//! the scene's own triangles, materials and trace kernels, as ground truth for the lattice
//! lighting. Rendering approximates what this computes; `forestcl reference` measures how far.
//!
//! - layout.rs: what kernels/path.cl shares with the host;
//! - twin.rs: the plain-Rust twin of the bounce kernel, for the tests;
//! - accum.rs: per-pixel sums, the standard error, the resumable state file and the EXR;
//! - progressive.rs: batches of passes over tiles and ranks, checkpoints, the time budget.
//!
//! One pass traces one path per pixel. Its camera ray is jittered within the pixel by
//! (pixel, pass, seed), and every later random number is a hash of the path's key and the
//! dimension, so a pixel's samples do not depend on tiling, rank count or resumption.

pub mod accum;
pub mod layout;
pub mod progressive;
pub mod twin;

use std::sync::Arc;

use crate::accel::layout::{HITS_F, HITS_U, RAYS};
use crate::accel::Accel;
use crate::cl::buffer::DeviceBuffer;
use crate::cl::kernel::{checked_kernel, CheckedKernel, KernelSig, Launch};
use crate::cl::Runtime;
use crate::error::Result;
use crate::render::camera::{primary_rays, ray_pixels, Camera, Tile};
use crate::render::layout::RtFrame;
use crate::render::primary::device_rays;
use crate::render::tracer::{Tracer, SAMPLES_PER_GROUP};
use layout::PtParams;

const BOUNCE: KernelSig = KernelSig::new(
    "pt_bounce",
    &[
        ("rays", "float*"),
        ("n", "uint"),
        ("hit_f", "float*"),
        ("hit_u", "uint*"),
        ("tris", "RtTri*"),
        ("attrs", "RtTriAttr*"),
        ("mats", "RtMaterial*"),
        ("texels", "uint*"),
        ("insts", "RtInstance*"),
        ("fr", "RtFrame*"),
        ("pp", "PtParams*"),
        ("keys", "uint*"),
        ("thr", "float*"),
        ("acc", "float*"),
        ("nee", "float*"),
        ("next", "float*"),
        ("shadow", "float*"),
        ("first", "float*"),
    ],
);
const GATHER: KernelSig = KernelSig::new(
    "pt_gather",
    &[
        ("n", "uint"),
        ("pp", "PtParams*"),
        ("occluded", "uint*"),
        ("nee", "float*"),
        ("acc", "float*"),
        ("dir", "float*"),
    ],
);

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[&BOUNCE, &GATHER];

/// Russian roulette starts at this bounce: the first bounces carry most of the light.
pub const RR_DEPTH: u32 = 3;

/// Where camera rays start within their pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum CameraSampling {
    /// Jittered anew each pass: the pixel's area average (a reference image).
    Area,
    /// Exactly `render`'s `spp` camera samples with its `seed`, every pass: the same surface
    /// points a render sees, so a comparison measures lighting, not aliasing.
    Render { spp: u32, seed: u64 },
}

/// How paths are traced: bounces, the scales rendering applies (so both answer the same
/// question; at scale 1 it is plain physics), camera samples and the paths' seed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathSettings {
    pub max_depth: u32,
    pub sky_scale: f32,
    pub sun_scale: f32,
    pub seed: u64,
    pub camera: CameraSampling,
}

impl PathSettings {
    /// The scene's ambient and indirect scales, with `max_depth` bounces, path `seed` and
    /// `camera` samples.
    pub fn for_scene(
        scene: &crate::scene::Scene,
        max_depth: u32,
        seed: u64,
        camera: CameraSampling,
    ) -> Self {
        let l = &scene.config.lighting;
        PathSettings {
            max_depth,
            sky_scale: l.ambient as f32,
            sun_scale: l.indirect as f32,
            seed,
            camera,
        }
    }
}

/// One pass of one tile: per pixel of the tile, the mean over its camera samples of the
/// beauty, of the direct layer (the sun at the first hit), of the indirect layer (beauty minus
/// direct on samples that hit a surface, 0 on sky samples, as render's) and of the coverage,
/// and what the last camera ray met (-1 sky, 0 ground, instance + 1).
#[derive(Clone, Debug, PartialEq)]
pub struct PassSamples {
    pub beauty: Vec<[f32; 3]>,
    pub direct: Vec<[f32; 3]>,
    pub indirect: Vec<[f32; 3]>,
    pub coverage: Vec<f32>,
    pub first: Vec<f32>,
}

/// The path-tracing kernels over an [`Accel`] on the device.
pub struct PathTracer {
    pub tracer: Tracer,
    bounce: CheckedKernel,
    gather: CheckedKernel,
    frame: DeviceBuffer<RtFrame>,
    params: DeviceBuffer<PtParams>,
    /// The last pass's path buffers, reused while tiles keep their size (every pass of every
    /// tile would otherwise allocate thirteen device buffers).
    paths: Option<Paths>,
}

/// What a reference image depends on in the scene: its settings, and the geometry, materials,
/// textures and instances as the device gets them.
pub fn scene_hash(scene: &crate::scene::Scene, a: &Accel) -> crate::bake::Hash64 {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    h.update(&serde_json::to_vec(&scene.config).expect("config serialises"));
    h.update(bytemuck::cast_slice(&a.tris));
    h.update(bytemuck::cast_slice(&a.attrs));
    h.update(bytemuck::cast_slice(&a.materials));
    h.update(bytemuck::cast_slice(&a.texels));
    h.update(bytemuck::cast_slice(&a.instances));
    crate::bake::Hash64(h.digest())
}

/// The key of sample `pass` of image pixel `pixel`: what every random number of its path is
/// hashed from.
pub fn path_key(pixel: u32, pass: u32, seed: u64) -> u32 {
    // Pixel and pass fill disjoint halves of the word: no two samples share a key before the
    // mixing (a shift that dropped the pass's high bits would repeat samples past 4096 passes).
    let mut g = crate::random::SplitMix64(seed ^ (pixel as u64) ^ ((pass as u64) << 32));
    (g.next_u64() >> 32) as u32
}

/// The camera jitter seed of pass `pass`.
fn pass_seed(seed: u64, pass: u32) -> u64 {
    crate::random::SplitMix64(seed ^ (pass as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)).next_u64()
}

impl PathTracer {
    pub fn new(rt: &Arc<Runtime>, accel: &Accel, frame: &RtFrame) -> Result<Self> {
        let tracer = Tracer::new(rt, accel)?;
        let q = &tracer.queue;
        Ok(PathTracer {
            bounce: checked_kernel(&rt.program, &BOUNCE)?,
            gather: checked_kernel(&rt.program, &GATHER)?,
            frame: DeviceBuffer::from_slice(&rt.context, q, &[*frame])?,
            params: DeviceBuffer::new(&rt.context, 1)?,
            paths: None,
            tracer,
        })
    }

    fn set_params(&mut self, depth: u32, s: &PathSettings) -> Result<()> {
        let p = PtParams {
            sky_scale: s.sky_scale,
            sun_scale: s.sun_scale,
            depth,
            max_depth: s.max_depth,
            rr_depth: RR_DEPTH,
            _pad: [0; 3],
        };
        self.params.write(&self.tracer.queue, &[p])
    }

    /// Enqueues `pt_bounce` on `b`'s current rays and hits.
    fn launch_bounce(&self, b: &Paths) -> Result<()> {
        let t = &self.tracer;
        Launch::new(&self.bounce)
            .buf("rays", &b.cur)
            .scalar("n", &(b.n as u32))
            .buf("hit_f", &b.hit_f)
            .buf("hit_u", &b.hit_u)
            .buf("tris", &t.tris)
            .buf("attrs", &t.attrs)
            .buf("mats", &t.mats)
            .buf("texels", &t.texels)
            .buf("insts", &t.insts)
            .buf("fr", &self.frame)
            .buf("pp", &self.params)
            .buf("keys", &b.keys)
            .buf("thr", &b.thr)
            .buf("acc", &b.acc)
            .buf("nee", &b.nee)
            .buf("next", &b.next)
            .buf("shadow", &b.shadow)
            .buf("first", &b.first)
            .run_spread(&t.queue, b.n, SAMPLES_PER_GROUP)
    }

    /// Pass `pass` of `tile` of a `w x h` image seen by `cam`.
    pub fn trace_pass(
        &mut self,
        cam: &Camera,
        tile: Tile,
        w: u32,
        h: u32,
        pass: u32,
        s: &PathSettings,
    ) -> Result<PassSamples> {
        let (rays, pixel) = match s.camera {
            CameraSampling::Area => primary_rays(cam, tile, w, h, 1, pass_seed(s.seed, pass)),
            // The renderer's own rays (made on the device), so that pixels compare sample
            // for sample.
            CameraSampling::Render { spp, seed } => (
                device_rays(
                    &self.tracer.rt,
                    &self.tracer.queue,
                    cam,
                    tile,
                    (w, h, spp, seed),
                )?,
                ray_pixels(tile, spp),
            ),
        };
        let per = match s.camera {
            CameraSampling::Area => 1,
            CameraSampling::Render { spp, .. } => spp,
        };
        // Sample k of a pixel in this pass keys its path as sub-pass pass * per + k.
        let mut seen = vec![0u32; (tile.w * tile.h) as usize];
        let keys: Vec<u32> = pixel
            .iter()
            .map(|p| match p {
                Some(p) => {
                    let (x, y) = (tile.x0 + p % tile.w, tile.y0 + p / tile.w);
                    let k = seen[*p as usize];
                    seen[*p as usize] += 1;
                    path_key(y * w + x, pass * per + k, s.seed)
                }
                None => 0,
            })
            .collect();
        let n = rays.n;
        let mut b = match self.paths.take() {
            Some(mut b) if b.n == n => {
                b.reset(&self.tracer.queue, &rays.data, &keys)?;
                b
            }
            _ => Paths::new(&self.tracer.rt, &self.tracer.queue, &rays.data, &keys)?,
        };
        for depth in 0..s.max_depth {
            self.set_params(depth, s)?;
            self.tracer.enqueue_closest(&b.cur, n, &b.hit_f, &b.hit_u)?;
            self.launch_bounce(&b)?;
            self.tracer.enqueue_occluded(&b.shadow, n, &b.occluded)?;
            Launch::new(&self.gather)
                .scalar("n", &(n as u32))
                .buf("pp", &self.params)
                .buf("occluded", &b.occluded)
                .buf("nee", &b.nee)
                .buf("acc", &b.acc)
                .buf("dir", &b.dir)
                .run_spread(&self.tracer.queue, n, SAMPLES_PER_GROUP)?;
            std::mem::swap(&mut b.cur, &mut b.next);
        }
        let q = &self.tracer.queue;
        let (acc, dir, first) = (b.acc.read(q)?, b.dir.read(q)?, b.first.read(q)?);
        self.paths = Some(b);
        let len = (tile.w * tile.h) as usize;
        let mut out = PassSamples {
            beauty: vec![[0.0; 3]; len],
            direct: vec![[0.0; 3]; len],
            indirect: vec![[0.0; 3]; len],
            coverage: vec![0.0; len],
            first: vec![-1.0; len],
        };
        // A pass's value of a pixel: the mean over its camera samples (one, or render's).
        let inv = 1.0 / per as f32;
        for (i, p) in pixel.iter().enumerate() {
            if let Some(p) = *p {
                let p = p as usize;
                let hit = first[i] >= 0.0;
                for c in 0..3 {
                    let (b, d) = (acc[c * n + i], dir[c * n + i]);
                    out.beauty[p][c] += b * inv;
                    out.direct[p][c] += d * inv;
                    if hit {
                        out.indirect[p][c] += (b - d) * inv;
                    }
                }
                if hit {
                    out.coverage[p] += inv;
                }
                // The last sample's, as render's instance channel.
                out.first[p] = first[i];
            }
        }
        Ok(out)
    }

    /// One `pt_bounce` at bounce `depth` on host buffers (for the tests against twin.rs):
    /// traces `rays` (closest hits), bounces, and returns the hits and every output buffer.
    pub fn probe_bounce(
        &mut self,
        rays: &[f32],
        keys: &[u32],
        thr: &[f32],
        depth: u32,
        s: &PathSettings,
    ) -> Result<BounceProbe> {
        self.set_params(depth, s)?;
        let q = &self.tracer.queue;
        let n = keys.len();
        let mut b = Paths::new(&self.tracer.rt, q, rays, keys)?;
        b.thr.write(q, thr)?;
        self.tracer.enqueue_closest(&b.cur, n, &b.hit_f, &b.hit_u)?;
        self.launch_bounce(&b)?;
        Ok(BounceProbe {
            hit_f: b.hit_f.read(q)?,
            hit_u: b.hit_u.read(q)?,
            thr: b.thr.read(q)?,
            acc: b.acc.read(q)?,
            nee: b.nee.read(q)?,
            next: b.next.read(q)?,
            shadow: b.shadow.read(q)?,
            first: b.first.read(q)?,
        })
    }
}

/// Hits and outputs of one bounce, read back.
pub struct BounceProbe {
    pub hit_f: Vec<f32>,
    pub hit_u: Vec<u32>,
    pub thr: Vec<f32>,
    pub acc: Vec<f32>,
    pub nee: Vec<f32>,
    pub next: Vec<f32>,
    pub shadow: Vec<f32>,
    pub first: Vec<f32>,
}

/// The device state of `n` paths (SoA; `n` a multiple of the packet width).
struct Paths {
    n: usize,
    cur: DeviceBuffer<f32>,
    next: DeviceBuffer<f32>,
    shadow: DeviceBuffer<f32>,
    hit_f: DeviceBuffer<f32>,
    hit_u: DeviceBuffer<u32>,
    occluded: DeviceBuffer<u32>,
    keys: DeviceBuffer<u32>,
    thr: DeviceBuffer<f32>,
    acc: DeviceBuffer<f32>,
    dir: DeviceBuffer<f32>,
    nee: DeviceBuffer<f32>,
    first: DeviceBuffer<f32>,
}

impl Paths {
    fn new(
        rt: &Runtime,
        q: &opencl3::command_queue::CommandQueue,
        rays: &[f32],
        keys: &[u32],
    ) -> Result<Self> {
        let ctx = &rt.context;
        let n = keys.len();
        let mut b = Paths {
            n,
            cur: DeviceBuffer::new(ctx, RAYS.len(n))?,
            next: DeviceBuffer::new(ctx, RAYS.len(n))?,
            shadow: DeviceBuffer::new(ctx, RAYS.len(n))?,
            hit_f: DeviceBuffer::new(ctx, HITS_F.len(n))?,
            hit_u: DeviceBuffer::new(ctx, HITS_U.len(n))?,
            occluded: DeviceBuffer::new(ctx, n)?,
            keys: DeviceBuffer::new(ctx, n)?,
            thr: DeviceBuffer::new(ctx, 3 * n)?,
            acc: DeviceBuffer::new(ctx, 3 * n)?,
            dir: DeviceBuffer::new(ctx, 3 * n)?,
            nee: DeviceBuffer::new(ctx, 3 * n)?,
            first: DeviceBuffer::new(ctx, n)?,
        };
        b.reset(q, rays, keys)?;
        Ok(b)
    }

    /// New camera rays and keys; throughput 1, sums 0, first hits "sky".
    fn reset(
        &mut self,
        q: &opencl3::command_queue::CommandQueue,
        rays: &[f32],
        keys: &[u32],
    ) -> Result<()> {
        self.cur.write(q, rays)?;
        self.keys.write(q, keys)?;
        self.thr.fill(q, 1.0)?;
        for b in [&mut self.acc, &mut self.dir, &mut self.nee] {
            b.fill(q, 0.0)?;
        }
        self.first.fill(q, -1.0)
    }
}
