//! Camera rays and their closest hits, kept on the device between frames. They depend on the
//! geometry, the camera and the frame's size, samples and seed, never on the sun: relighting
//! a fixed shot (a sun animation, a TD trying suns, `render --repeat`) then traces only the
//! shadow rays and shades. Tiles are kept while they fit a quarter of the memory budget;
//! another size, sample count or seed drops what was kept.

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

use super::camera::{primary_rays, Camera, Tile};
use super::job::FrameSpec;
use super::tracer::Tracer;
use crate::cl::buffer::DeviceBuffer;
use crate::error::Result;
use crate::kernels::runtime;

/// Device bytes per kept ray: 7 ray floats, 3 hit floats, 2 hit uints; plus its pixel index on
/// the host.
pub const BYTES_PER_RAY: u64 = 12 * 4 + 8;

/// One tile's camera rays (SoA, `n` of them) and their closest hits, on the device.
pub struct Primary {
    pub n: usize,
    pub hit_u: DeviceBuffer<u32>,
    pub hit_f: DeviceBuffer<f32>,
    pub rays: DeviceBuffer<f32>,
    /// Ray i's pixel within the tile; None for padding.
    pub pixel: Vec<Option<u32>>,
}

/// What a kept set was made for: everything but the sun that decides a camera ray.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct FrameKey {
    width: u32,
    height: u32,
    spp: u32,
    seed: u64,
}

impl FrameKey {
    fn of(f: &FrameSpec) -> Self {
        FrameKey {
            width: f.width,
            height: f.height,
            spp: f.spp,
            seed: f.seed,
        }
    }
}

/// The kept tiles of the current frame key, within a byte limit.
pub struct KeptPrimary {
    /// False: every frame traces its camera rays.
    enabled: bool,
    limit: u64,
    state: RefCell<Kept>,
}

#[derive(Default)]
struct Kept {
    key: Option<FrameKey>,
    tiles: HashMap<Tile, Rc<Primary>>,
    bytes: u64,
}

impl KeptPrimary {
    /// Keeps at most `limit` bytes (device and host together).
    pub fn new(limit: u64) -> Self {
        KeptPrimary {
            enabled: true,
            limit,
            state: RefCell::default(),
        }
    }

    /// Whether tiles are kept; off also drops what was kept.
    pub fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
        if !on {
            *self.state.borrow_mut() = Kept::default();
        }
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
        let key = FrameKey::of(f);
        let mut st = self.state.borrow_mut();
        if st.key != Some(key) {
            *st = Kept {
                key: Some(key),
                ..Kept::default()
            };
        }
        if let Some(p) = st.tiles.get(&tile) {
            return Ok((p.clone(), false));
        }
        let p = Rc::new(trace(tracer, cam, tile, f)?);
        let bytes = p.n as u64 * BYTES_PER_RAY;
        if self.enabled && st.bytes + bytes <= self.limit {
            st.bytes += bytes;
            st.tiles.insert(tile, p.clone());
        }
        Ok((p, true))
    }
}

/// Generates `tile`'s camera rays, uploads them and enqueues their closest hits.
fn trace(tracer: &Tracer, cam: &Camera, tile: Tile, f: &FrameSpec) -> Result<Primary> {
    let ctx = &runtime()?.context;
    let (rays, pixel) = primary_rays(cam, tile, f.width, f.height, f.spp, f.seed);
    let n = rays.n;
    let rb = DeviceBuffer::from_slice(ctx, &tracer.queue, &rays.data)?;
    let hit_f = DeviceBuffer::<f32>::new(ctx, 3 * n)?;
    let hit_u = DeviceBuffer::<u32>::new(ctx, 2 * n)?;
    tracer.enqueue_closest(&rb, n, &hit_f, &hit_u)?;
    Ok(Primary {
        n,
        rays: rb,
        hit_f,
        hit_u,
        pixel,
    })
}
