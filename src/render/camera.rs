//! The pinhole camera and its primary rays. Sampling is stratified (spp = k^2 strata per
//! pixel) with a jitter that depends only on (pixel, sample, seed), so an image is the same
//! however it is split into tiles. Rays are ordered so that each packet of 8 holds
//! neighbouring pixels: 4 x 2 pixels at 1 spp, 2 x 1 pixels of 4 samples at 4 spp.

use glam::{DVec3, Vec3A};

use super::layout::RtCamera;
use super::tracer::RayBatch;
use crate::config::CameraDef;
use crate::random::SplitMix64;
use crate::scene::Scene;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    pub forward: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    /// tan(vertical fov / 2).
    pub tan_half: f64,
}

impl Camera {
    pub fn from_def(c: &CameraDef) -> Self {
        let position = DVec3::from(c.position);
        let forward = (DVec3::from(c.look_at) - position).normalize();
        let right = forward.cross(DVec3::from(c.up)).normalize();
        Camera {
            position,
            forward,
            right,
            up: right.cross(forward),
            tan_half: (c.fov.to_radians() * 0.5).tan(),
        }
    }

    /// The scene's camera, or one framing every instance from the south, a little above.
    pub fn for_scene(s: &Scene) -> Self {
        if let Some(c) = &s.config.camera {
            return Self::from_def(c);
        }
        let (lo, hi) = s.bounds();
        let centre = (lo + hi) * 0.5;
        let radius = (hi - lo).length() * 0.5;
        let fov: f64 = 40.0;
        let dist = radius / (fov.to_radians() * 0.5).sin();
        let dir = DVec3::new(0.0, -1.0, 0.35).normalize();
        Self::from_def(&CameraDef {
            position: (centre + dir * dist).to_array(),
            look_at: centre.to_array(),
            up: [0.0, 0.0, 1.0],
            fov,
        })
    }

    /// The camera as kernels/camera.cl reads it, for a `w x h` image at `spp` samples.
    pub fn to_rt(&self, w: u32, h: u32, spp: u32) -> RtCamera {
        let v4 = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32, 0.0];
        let aspect = w as f64 / h as f64;
        RtCamera {
            position: v4(self.position),
            forward: v4(self.forward),
            right: v4(self.right),
            up: v4(self.up),
            scale: [
                (self.tan_half * aspect) as f32,
                self.tan_half as f32,
                0.0,
                0.0,
            ],
            image: [w, h, spp, strata(spp)],
        }
    }

    /// Unit direction through image point (x, y) in pixels of a `w x h` image (y down).
    pub fn direction(&self, x: f64, y: f64, w: u32, h: u32) -> DVec3 {
        let aspect = w as f64 / h as f64;
        let sx = (2.0 * x / w as f64 - 1.0) * self.tan_half * aspect;
        let sy = (1.0 - 2.0 * y / h as f64) * self.tan_half;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }
}

/// A rectangle of pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Tile {
    pub x0: u32,
    pub y0: u32,
    pub w: u32,
    pub h: u32,
}

impl Tile {
    /// The whole `w x h` image as one tile.
    pub fn whole(w: u32, h: u32) -> Self {
        Tile { x0: 0, y0: 0, w, h }
    }
}

/// Jitter in [0, 1)^2 of sample `s` of pixel (x, y).
pub fn jitter(x: u32, y: u32, s: u32, seed: u64) -> (f64, f64) {
    let mut g = SplitMix64(seed ^ ((x as u64) << 40) ^ ((y as u64) << 16) ^ s as u64);
    g.next_u64();
    (g.uniform(), g.uniform())
}

/// Strata per side for `spp` samples (1 or 4).
fn strata(spp: u32) -> u32 {
    (spp as f64).sqrt().round() as u32
}

/// Pixels across and down that each packet of 8 rays covers at `spp` (1 or 4).
fn block(spp: u32) -> (u32, u32) {
    if spp == 1 {
        (4, 2)
    } else {
        (2, 1)
    }
}

/// How many rays `tile` has at `spp`, padding to whole packets included.
pub fn ray_count(tile: Tile, spp: u32) -> usize {
    let (bw, bh) = block(spp);
    (tile.w.div_ceil(bw) * tile.h.div_ceil(bh) * bw * bh * spp) as usize
}

/// The tile pixel of each of `tile`'s rays at `spp` (None: padding), in ray order.
pub fn ray_pixels(tile: Tile, spp: u32) -> Vec<Option<u32>> {
    let (bw, bh) = block(spp);
    let (nbx, nby) = (tile.w.div_ceil(bw), tile.h.div_ceil(bh));
    let mut pixel = Vec::with_capacity(ray_count(tile, spp));
    for by in 0..nby {
        for bx in 0..nbx {
            for dy in 0..bh {
                for dx in 0..bw {
                    let (tx, ty) = (bx * bw + dx, by * bh + dy);
                    let p = (tx < tile.w && ty < tile.h).then_some(ty * tile.w + tx);
                    pixel.extend(std::iter::repeat_n(p, spp as usize));
                }
            }
        }
    }
    pixel
}

/// Primary rays of `tile` (the host reference of kernels/camera.cl's rt_camera_rays, in f64
/// where the kernel computes in f32); `pixel[i]` is ray i's pixel within the tile
/// (`ray_pixels`), None for padding.
pub fn primary_rays(
    cam: &Camera,
    tile: Tile,
    w: u32,
    h: u32,
    spp: u32,
    seed: u64,
) -> (RayBatch, Vec<Option<u32>>) {
    let k = strata(spp);
    let pixel = ray_pixels(tile, spp);
    let mut batch = RayBatch::new(pixel.len());
    let o: Vec3A = cam.position.as_vec3().into();
    for (i, p) in pixel.iter().enumerate() {
        let Some(p) = *p else { continue };
        let s = i as u32 % spp;
        let (px, py) = (tile.x0 + p % tile.w, tile.y0 + p / tile.w);
        let (jx, jy) = jitter(px, py, s, seed);
        let (sx, sy) = ((s % k) as f64, (s / k) as f64);
        let d = cam.direction(
            px as f64 + (sx + jx) / k as f64,
            py as f64 + (sy + jy) / k as f64,
            w,
            h,
        );
        batch.set(i, o, d.as_vec3().into(), 1e30);
    }
    (batch, pixel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_cover_each_pixel_spp_times_and_do_not_depend_on_tiling() {
        let cam = Camera::from_def(&CameraDef {
            position: [0.0, -10.0, 2.0],
            look_at: [0.0, 0.0, 2.0],
            up: [0.0, 0.0, 1.0],
            fov: 40.0,
        });
        for spp in [1, 4] {
            let full = Tile::whole(13, 7);
            let (b, px) = primary_rays(&cam, full, 13, 7, spp, 3);
            let mut seen = vec![0; 13 * 7];
            for p in px.iter().flatten() {
                seen[*p as usize] += 1;
            }
            assert!(seen.iter().all(|&c| c == spp));
            // The same pixel from a sub-tile gets the same rays.
            let sub = Tile {
                x0: 5,
                y0: 2,
                w: 4,
                h: 3,
            };
            let (b2, px2) = primary_rays(&cam, sub, 13, 7, spp, 3);
            let pick = |b: &RayBatch, px: &[Option<u32>], want: u32| -> Vec<[f32; 3]> {
                let mut v: Vec<[f32; 3]> = (0..b.n)
                    .filter(|&i| px[i] == Some(want))
                    .map(|i| b.get(i).1.to_array())
                    .collect();
                v.sort_by(|a, c| a.partial_cmp(c).unwrap());
                v
            };
            // Pixel (6, 3): index 3 * 13 + 6 in the full tile, (1, 1) -> 1 * 4 + 1 in the sub-tile.
            assert_eq!(pick(&b, &px, 3 * 13 + 6), pick(&b2, &px2, 5));
        }
    }
}
