//! The camera's kernels against their host references: the rays of a tile (render::camera::
//! primary_rays, in f64) and the averaging of shaded samples into pixels (render::pixels::
//! accumulate). Rays: origins, tmax and padding exact, directions within 1e-6 (the kernel
//! works in f32). Pixels: exact but for the renormalised normal (within 1e-6).

mod common;

use forestcl::cl::buffer::DeviceBuffer;
use forestcl::config::CameraDef;
use forestcl::random::SplitMix64;
use forestcl::render::camera::{primary_rays, ray_count, ray_pixels, Camera, Tile};
use forestcl::render::layout::{CH_DEPTH, CH_INSTANCE, CH_NORMAL, SHADE_CHANNELS};
use forestcl::render::pixels::{accumulate, Accumulator};
use forestcl::render::primary::device_rays;

fn camera() -> Camera {
    Camera::from_def(&CameraDef {
        position: [1.5, -12.0, 3.0],
        look_at: [0.2, 0.0, 4.1],
        up: [0.0, 0.0, 1.0],
        fov: 47.0,
    })
}

/// Whole tiles, edge tiles that need padding, and one of a single pixel.
fn tiles() -> Vec<Tile> {
    let t = |x0, y0, w, h| Tile { x0, y0, w, h };
    vec![
        t(0, 0, 64, 64),
        t(192, 64, 37, 29),
        t(5, 3, 1, 1),
        t(0, 96, 229, 7),
    ]
}

#[test]
fn camera_kernel_makes_the_host_reference_rays() {
    let q = common::runtime().queue().unwrap();
    let cam = camera();
    let (w, h) = (229, 103);
    let mut worst = 0.0f32;
    for spp in [1, 4] {
        for seed in [1, 0xDEAD_BEEF_0123] {
            for tile in tiles() {
                let (want, pixel) = primary_rays(&cam, tile, w, h, spp, seed);
                let got =
                    device_rays(&common::runtime(), &q, &cam, tile, (w, h, spp, seed)).unwrap();
                assert_eq!(got.n, want.n);
                assert_eq!(got.n, ray_count(tile, spp));
                assert_eq!(pixel, ray_pixels(tile, spp));
                for (i, px) in pixel.iter().enumerate() {
                    let (o, d, t) = want.get(i);
                    let (go, gd, gt) = got.get(i);
                    assert_eq!((o, t), (go, gt), "ray {i} of {tile:?} at {spp} spp");
                    if px.is_none() {
                        assert_eq!(gd, d, "padding ray {i}");
                        continue;
                    }
                    let e = (gd - d).abs().max_element();
                    worst = worst.max(e);
                    assert!(
                        e <= 1e-6,
                        "ray {i} of {tile:?} at {spp} spp: {gd} against {d}"
                    );
                }
            }
        }
    }
    eprintln!("largest direction difference: {worst:e}");
}

#[test]
fn accumulate_kernel_averages_samples_as_the_host_reference() {
    let rt = common::runtime();
    let q = rt.queue().unwrap();
    let acc = Accumulator::new(&rt).unwrap();
    let mut g = SplitMix64(11);
    for spp in [1, 4] {
        for tile in tiles() {
            let pixel = ray_pixels(tile, spp);
            let n = pixel.len();
            let mut samples = vec![0.0f32; SHADE_CHANNELS * n];
            for i in 0..n {
                for c in 0..SHADE_CHANNELS {
                    samples[i * SHADE_CHANNELS + c] = (g.uniform() * 4.0 - 1.0) as f32;
                }
                let u = g.uniform();
                // Sky samples: infinite depth, no normal; instances are small integers.
                if u < 0.2 {
                    samples[i * SHADE_CHANNELS + CH_DEPTH] = f32::INFINITY;
                    (0..3).for_each(|k| samples[i * SHADE_CHANNELS + CH_NORMAL + k] = 0.0);
                } else {
                    samples[i * SHADE_CHANNELS + CH_DEPTH] = (u * 100.0) as f32;
                }
                samples[i * SHADE_CHANNELS + CH_INSTANCE] = (g.next_u64() % 7) as f32;
            }
            let want = accumulate(&samples, &pixel, tile, spp);
            let src = DeviceBuffer::from_slice(&rt.context, &q, &samples).unwrap();
            let px = DeviceBuffer::<f32>::new(&rt.context, want.data.len()).unwrap();
            acc.enqueue(&q, &src, n, tile, spp, &px).unwrap();
            let got = px.read(&q).unwrap();
            for (k, (a, b)) in got.iter().zip(&want.data).enumerate() {
                let c = k % SHADE_CHANNELS;
                if (CH_NORMAL..CH_NORMAL + 3).contains(&c) {
                    assert!(
                        (a - b).abs() <= 1e-6,
                        "{tile:?} {spp} spp, value {k}: {a} against {b}"
                    );
                } else {
                    assert_eq!(
                        a.to_bits(),
                        b.to_bits(),
                        "{tile:?} {spp} spp, value {k}: {a} against {b}"
                    );
                }
            }
        }
    }
}
