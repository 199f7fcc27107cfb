//! Camera rays and their closest hits, made on the device (kernels/camera.cl) and kept there
//! between frames. They depend on the geometry, the camera and the frame's size, samples and
//! seed, never on the sun: relighting a fixed shot (a sun animation, a TD trying suns,
//! `render --repeat`) then traces only the shadow rays and shades. Tiles are kept while they
//! fit a quarter of the memory budget; another camera, size, sample count or seed drops what
//! was kept. A tile that is not kept lends its buffers to the next one.

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

use super::camera::{ray_count, Camera, Tile};
use super::layout::RtCamera;
use super::spec::FrameSpec;
use super::tracer::{RayBatch, Tracer, SAMPLES_PER_GROUP};
use opencl3::command_queue::CommandQueue;

use crate::accel::layout::{HITS_F, HITS_U, RAYS};
use crate::cl::buffer::DeviceBuffer;
use crate::cl::kernel::{checked_kernel, CheckedKernel, KernelSig, Launch};
use crate::cl::Runtime;
use crate::error::Result;

const CAMERA_RAYS: KernelSig = KernelSig {
    name: "rt_camera_rays",
    args: &[
        ("rays", "float*"),
        ("n", "uint"),
        ("cam", "RtCamera*"),
        ("x0", "uint"),
        ("y0", "uint"),
        ("tw", "uint"),
        ("th", "uint"),
        ("seed", "ulong"),
    ],
};

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[&CAMERA_RAYS];

/// Device bytes per kept ray: 7 ray floats, 3 hit floats, 2 hit uints.
pub const BYTES_PER_RAY: u64 = 12 * 4;

/// One tile's camera rays (SoA, `n` of them, in buffers of room for at least `n`) and their
/// closest hits, on the device.
pub struct Primary {
    pub n: usize,
    pub hit_u: DeviceBuffer<u32>,
    pub hit_f: DeviceBuffer<f32>,
    pub rays: DeviceBuffer<f32>,
}

impl Primary {
    fn new(rt: &Runtime, n: usize) -> Result<Self> {
        let ctx = &rt.context;
        Ok(Primary {
            n,
            rays: DeviceBuffer::new(ctx, RAYS.len(n))?,
            hit_f: DeviceBuffer::new(ctx, HITS_F.len(n))?,
            hit_u: DeviceBuffer::new(ctx, HITS_U.len(n))?,
        })
    }

    /// Rays the buffers have room for.
    fn room(&self) -> usize {
        self.rays.len() / 7
    }
}

/// What a kept set was made for: everything but the sun that decides a camera ray.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FrameKey {
    camera: RtCamera,
    seed: u64,
}

/// The kept tiles of the current frame key, within a byte limit.
pub struct KeptPrimary {
    /// False: every frame traces its camera rays.
    enabled: bool,
    limit: u64,
    rays: CheckedKernel,
    state: RefCell<Kept>,
}

#[derive(Default)]
struct Kept {
    key: Option<FrameKey>,
    camera: Option<DeviceBuffer<RtCamera>>,
    tiles: HashMap<Tile, Rc<Primary>>,
    bytes: u64,
    /// The last tile traced and not kept: its buffers serve the next one once it is dropped.
    spare: Option<Rc<Primary>>,
}

impl KeptPrimary {
    /// Keeps at most `limit` bytes.
    pub fn new(rt: &Runtime, limit: u64) -> Result<Self> {
        Ok(KeptPrimary {
            enabled: true,
            limit,
            rays: checked_kernel(&rt.program, &CAMERA_RAYS)?,
            state: RefCell::default(),
        })
    }

    /// Whether tiles are kept; off also drops what was kept.
    pub fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
        if !on {
            self.forget();
        }
    }

    /// Drops every kept tile (hits traced by another kernel shape, say).
    pub fn forget(&mut self) {
        let st = self.state.get_mut();
        st.tiles.clear();
        st.bytes = 0;
    }

    /// `tile`'s camera rays with their closest hits enqueued on the tracer's queue, and whether
    /// they were traced now (false: kept from an earlier frame, nothing enqueued).
    pub fn get(
        &self,
        tracer: &Tracer,
        cam: &Camera,
        tile: Tile,
        f: &FrameSpec,
    ) -> Result<(Rc<Primary>, bool)> {
        let key = FrameKey {
            camera: cam.to_rt(f.width, f.height, f.spp),
            seed: f.seed,
        };
        let mut st = self.state.borrow_mut();
        let st = &mut *st;
        if st.key != Some(key) || st.camera.is_none() {
            st.tiles.clear();
            st.bytes = 0;
            let ctx = &tracer.rt.context;
            let q = &tracer.queue;
            st.camera = Some(DeviceBuffer::from_slice(ctx, q, &[key.camera])?);
            st.key = Some(key);
        }
        if let Some(p) = st.tiles.get(&tile) {
            return Ok((p.clone(), false));
        }
        let n = ray_count(tile, f.spp);
        let reuse = st
            .spare
            .take()
            .and_then(|p| Rc::try_unwrap(p).ok())
            .filter(|p| p.room() >= n);
        let mut p = match reuse {
            Some(p) => p,
            None => Primary::new(&tracer.rt, n)?,
        };
        p.n = n;
        let camera = st.camera.as_ref().expect("set above");
        enqueue_rays(&self.rays, &tracer.queue, &p.rays, n, camera, tile, f.seed)?;
        tracer.enqueue_closest(&p.rays, n, &p.hit_f, &p.hit_u)?;
        let p = Rc::new(p);
        let bytes = p.room() as u64 * BYTES_PER_RAY;
        if self.enabled && st.bytes + bytes <= self.limit {
            st.bytes += bytes;
            st.tiles.insert(tile, p.clone());
        } else {
            st.spare = Some(p.clone());
        }
        Ok((p, true))
    }
}

/// Enqueues `tile`'s `n` camera rays into `rays` (kernels/camera.cl).
fn enqueue_rays(
    k: &CheckedKernel,
    queue: &CommandQueue,
    rays: &DeviceBuffer<f32>,
    n: usize,
    camera: &DeviceBuffer<RtCamera>,
    tile: Tile,
    seed: u64,
) -> Result<()> {
    Launch::new(k)
        .buf("rays", rays)
        .scalar("n", &(n as u32))
        .buf("cam", camera)
        .scalar("x0", &tile.x0)
        .scalar("y0", &tile.y0)
        .scalar("tw", &tile.w)
        .scalar("th", &tile.h)
        .scalar("seed", &seed)
        .run_spread(queue, n, SAMPLES_PER_GROUP)
}

/// `tile`'s camera rays as the renderer makes them on the device, read back: the samples of
/// `render --spp spp --seed seed` for the reference path tracer, and the kernel's test against
/// [`super::camera::primary_rays`].
pub fn device_rays(
    rt: &Runtime,
    queue: &CommandQueue,
    cam: &Camera,
    tile: Tile,
    (w, h, spp, seed): (u32, u32, u32, u64),
) -> Result<RayBatch> {
    let k = checked_kernel(&rt.program, &CAMERA_RAYS)?;
    let n = ray_count(tile, spp);
    let rays = DeviceBuffer::new(&rt.context, RAYS.len(n))?;
    let camera = DeviceBuffer::from_slice(&rt.context, queue, &[cam.to_rt(w, h, spp)])?;
    enqueue_rays(&k, queue, &rays, n, &camera, tile, seed)?;
    Ok(RayBatch {
        n,
        data: rays.read(queue)?,
    })
}
