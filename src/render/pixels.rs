//! An image or a tile as the renderer holds it, and how shaded samples become its pixels: on
//! the device ([`Accumulator`], kernels/camera.cl) and on the host ([`accumulate`], its
//! reference).

use opencl3::command_queue::CommandQueue;

use super::camera::Tile;
use super::layout::{CH_DEPTH, CH_INSTANCE, CH_NORMAL, SHADE_CHANNELS};
use super::tracer::SAMPLES_PER_GROUP;
use crate::cl::buffer::DeviceBuffer;
use crate::cl::kernel::{checked_kernel, CheckedKernel, KernelSig, Launch};
use crate::cl::Runtime;
use crate::error::Result;

const ACCUMULATE: KernelSig = KernelSig {
    name: "rt_accumulate",
    args: &[
        ("samples", "float*"),
        ("tw", "uint"),
        ("th", "uint"),
        ("spp", "uint"),
        ("px", "float*"),
    ],
};

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[&ACCUMULATE];

/// Pixels of an image or tile, `SHADE_CHANNELS` floats each: rgb, alpha, direct rgb, indirect
/// rgb, depth, normal xyz, instance + 1, leaf share.
#[derive(Clone, Debug, PartialEq)]
pub struct Pixels {
    pub w: u32,
    pub h: u32,
    pub data: Vec<f32>,
}

impl Pixels {
    pub fn new(w: u32, h: u32) -> Self {
        Pixels {
            w,
            h,
            data: vec![0.0; (w * h) as usize * SHADE_CHANNELS],
        }
    }

    pub fn pixel(&self, x: u32, y: u32) -> &[f32] {
        let k = (y * self.w + x) as usize * SHADE_CHANNELS;
        &self.data[k..k + SHADE_CHANNELS]
    }

    /// Copies `tile` (its own pixels) into place.
    pub fn paste(&mut self, tile: Tile, p: &Pixels) {
        for y in 0..tile.h {
            let src = (y * p.w) as usize * SHADE_CHANNELS;
            let dst = ((tile.y0 + y) * self.w + tile.x0) as usize * SHADE_CHANNELS;
            let len = tile.w as usize * SHADE_CHANNELS;
            self.data[dst..dst + len].copy_from_slice(&p.data[src..src + len]);
        }
    }
}

/// `tile`'s pixels from its shaded samples (`SHADE_CHANNELS` floats each, as kernels/shade.cl
/// writes them), sample i belonging to tile pixel `pixel[i]` (None: padding): each channel's mean over the pixel's
/// `spp` samples, except the nearest depth, the last sample's instance, and the mean normal
/// renormalised.
pub fn accumulate(samples: &[f32], pixel: &[Option<u32>], tile: Tile, spp: u32) -> Pixels {
    let mut px = Pixels::new(tile.w, tile.h);
    let mut depth = vec![f32::INFINITY; (tile.w * tile.h) as usize];
    let inv = 1.0 / spp as f32;
    for (i, p) in pixel.iter().enumerate() {
        let Some(p) = *p else { continue };
        let dst = &mut px.data[p as usize * SHADE_CHANNELS..][..SHADE_CHANNELS];
        for (c, d) in dst.iter_mut().enumerate() {
            match c {
                CH_DEPTH => {}
                CH_INSTANCE => *d = samples[i * SHADE_CHANNELS + c],
                _ => *d += samples[i * SHADE_CHANNELS + c] * inv,
            }
        }
        depth[p as usize] = depth[p as usize].min(samples[i * SHADE_CHANNELS + CH_DEPTH]);
    }
    for (k, d) in depth.into_iter().enumerate() {
        let p = &mut px.data[k * SHADE_CHANNELS..][..SHADE_CHANNELS];
        p[CH_DEPTH] = d;
        let normal = &mut p[CH_NORMAL..CH_NORMAL + 3];
        let l = normal.iter().map(|v| v * v).sum::<f32>().sqrt();
        if l > 0.0 {
            normal.iter_mut().for_each(|v| *v /= l);
        }
    }
    px
}

/// Averages a tile's shaded samples into its pixels on the device, as [`accumulate`] does.
pub struct Accumulator {
    kernel: CheckedKernel,
}

impl Accumulator {
    pub fn new(rt: &Runtime) -> Result<Self> {
        Ok(Accumulator {
            kernel: checked_kernel(&rt.program, &ACCUMULATE)?,
        })
    }

    /// Enqueues `tile`'s pixels (`SHADE_CHANNELS` floats each, row-major) into `px` from the
    /// `n` samples in `samples` (`SHADE_CHANNELS` floats each, in the camera rays' order at
    /// `spp`).
    pub fn enqueue(
        &self,
        queue: &CommandQueue,
        samples: &DeviceBuffer<f32>,
        n: usize,
        tile: Tile,
        spp: u32,
        px: &DeviceBuffer<f32>,
    ) -> Result<()> {
        assert!(samples.len() >= SHADE_CHANNELS * n);
        assert!(px.len() >= SHADE_CHANNELS * (tile.w * tile.h) as usize);
        Launch::new(&self.kernel)
            .buf("samples", samples)
            .scalar("tw", &tile.w)
            .scalar("th", &tile.h)
            .scalar("spp", &spp)
            .buf("px", px)
            .run_spread(queue, (tile.w * tile.h) as usize, SAMPLES_PER_GROUP)
    }
}
