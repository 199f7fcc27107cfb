//! What eval measures of one image against its reference: sums per band over classes of
//! pixels (plant, leaf / bark, sunlit / shaded, per instance, the ground and the ground near
//! plants), and relative RMSEs per pixel and on 8 x 8 blocks.

use std::collections::BTreeMap;

use glam::DVec3;

use crate::io::srgb::{luminance, luminance_rgb};
use crate::render::camera::Camera;
use crate::render::layout::{
    CH_DEPTH, CH_DIRECT, CH_INDIRECT, CH_INSTANCE, CH_LEAF, CH_RGB, SHADE_CHANNELS,
};
use crate::render::pixels::Pixels;

/// Render and reference sums of one quantity per band over a class of pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sums {
    pub render: [f64; 3],
    pub reference: [f64; 3],
    pub pixels: usize,
}

impl Sums {
    fn add(&mut self, f: &[f32], r: &[f32]) {
        for c in 0..3 {
            self.render[c] += f[c] as f64;
            self.reference[c] += r[c] as f64;
        }
        self.pixels += 1;
    }

    /// Render over reference in luminance; None where the class has no pixel or the reference
    /// sums to zero. Differences of images (the ground's part) may be negative in both.
    pub fn ratio(&self) -> Option<f64> {
        let (f, r) = (luminance_rgb(self.render), luminance_rgb(self.reference));
        (self.pixels > 0 && r != 0.0).then(|| f / r)
    }

    /// Render over reference per band (R, G, B); None as for [`Sums::ratio`], in any band.
    pub fn band_ratios(&self) -> Option<[f64; 3]> {
        (self.pixels > 0 && self.reference.iter().all(|&r| r != 0.0))
            .then(|| [0, 1, 2].map(|c| self.render[c] / self.reference[c]))
    }
}

/// What each pixel is, from the render (its camera samples are the reference's, so both see
/// the same first surfaces).
#[derive(Clone, Debug, PartialEq)]
pub struct Classes {
    /// Per pixel: what the camera met (0 the ground or the sky, else instance + 1), mostly
    /// leaf, sunlit, the ground (some sample met it: a finite depth), and for ground pixels
    /// whether they lie under an instance's footprint.
    pub id: Vec<f32>,
    pub leaf: Vec<bool>,
    pub lit: Vec<bool>,
    pub ground: Vec<bool>,
    pub near: Vec<bool>,
}

impl Classes {
    /// The classes of `img`: ground points (camera + depth along the pixel's centre ray) are
    /// near plants when they lie inside one of `footprints` (world x-y boxes: min, max).
    pub fn of(img: &Pixels, camera: &Camera, footprints: &[([f64; 2], [f64; 2])]) -> Self {
        let (w, h) = (img.w as usize, img.h as usize);
        let ch = |k: usize, c: usize| img.data[k * SHADE_CHANNELS + c];
        let mut out = Classes {
            id: Vec::with_capacity(w * h),
            leaf: Vec::with_capacity(w * h),
            lit: Vec::with_capacity(w * h),
            ground: Vec::with_capacity(w * h),
            near: Vec::with_capacity(w * h),
        };
        for k in 0..w * h {
            let id = ch(k, CH_INSTANCE);
            out.id.push(id);
            out.leaf.push(ch(k, CH_LEAF) >= 0.5);
            out.lit
                .push(luminance(&img.data[k * SHADE_CHANNELS + CH_DIRECT..][..3]) > 0.0);
            let depth = ch(k, CH_DEPTH) as f64;
            let ground = id == 0.0 && depth.is_finite();
            out.ground.push(ground);
            let near = ground && {
                let d = camera.direction((k % w) as f64 + 0.5, (k / w) as f64 + 0.5, img.w, img.h);
                let p: DVec3 = camera.position + d * depth;
                footprints
                    .iter()
                    .any(|(lo, hi)| p.x >= lo[0] && p.x <= hi[0] && p.y >= lo[1] && p.y <= hi[1])
            };
            out.near.push(near);
        }
        out
    }
}

/// Errors of an image against the reference. Ratios are of indirect light unless named
/// otherwise; RMSEs are in luminance, relative to the reference's mean.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metrics {
    /// Plant pixels (render and reference see the same instance).
    pub indirect: Sums,
    pub leaf: Sums,
    pub bark: Sums,
    /// Sunlit plant pixels (the render's direct layer > 0) and shaded ones: how well the
    /// lit/shaded contrast of indirect light is kept.
    pub lit: Sums,
    pub shaded: Sums,
    /// Ground pixels in both, all of them and those under a plant's footprint.
    pub ground: Sums,
    pub ground_near: Sums,
    /// Per scene instance in view.
    pub per_instance: BTreeMap<usize, Sums>,
    /// Direct light on plant pixels (1 when camera, sun and units agree).
    pub direct: Sums,
    /// RMSE of indirect luminance per pixel, and on sums over 8 x 8 blocks of pixels.
    pub indirect_rmse: f64,
    pub indirect_rmse_8x8: f64,
    /// The same of beauty luminance.
    pub beauty_rmse: f64,
    pub beauty_rmse_8x8: f64,
    /// The reference's beauty luminance summed over plant pixels.
    pub beauty_reference: f64,
}

impl Metrics {
    /// The plant pixels' indirect ratio in luminance (0 where none is in view).
    pub fn indirect_ratio(&self) -> f64 {
        self.indirect.ratio().unwrap_or(0.0)
    }

    pub fn direct_ratio(&self) -> f64 {
        self.direct.ratio().unwrap_or(0.0)
    }

    pub fn plant_pixels(&self) -> usize {
        self.indirect.pixels
    }
}

/// Compares `img` with `reference` (same size) over the classes `cl` of `img`'s pixels.
pub fn compare(img: &Pixels, reference: &Pixels, cl: &Classes) -> Metrics {
    compare_relative(img, reference, cl, None)
}

/// As [`compare`], with the RMSEs relative to `whole`'s reference means (indirect, beauty)
/// instead of `reference`'s own: for a part of an image (the ground's, a difference that may
/// sum to nearly zero), its error as a share of the whole image's light.
pub fn compare_relative(
    img: &Pixels,
    reference: &Pixels,
    cl: &Classes,
    whole: Option<&Metrics>,
) -> Metrics {
    let (w, h) = (img.w as usize, img.h as usize);
    fn at(p: &Pixels, k: usize, c: usize) -> &[f32] {
        &p.data[k * SHADE_CHANNELS + c..][..3]
    }
    let lum = |p: &Pixels, k: usize, c: usize| luminance(at(p, k, c));
    let mut m = Metrics::default();
    let (mut e2i, mut e2b, mut sb) = (0.0, 0.0, 0.0);
    let mut blocks: BTreeMap<(usize, usize), [f64; 4]> = BTreeMap::new();
    for k in 0..w * h {
        let id = reference.data[k * SHADE_CHANNELS + CH_INSTANCE];
        if id != cl.id[k] {
            continue;
        }
        let (fi, ri) = (at(img, k, CH_INDIRECT), at(reference, k, CH_INDIRECT));
        if id == 0.0 {
            if !cl.ground[k] {
                continue;
            }
            m.ground.add(fi, ri);
            if cl.near[k] {
                m.ground_near.add(fi, ri);
            }
            continue;
        }
        let (li, lr) = (luminance(fi), luminance(ri));
        let (fb, rb) = (lum(img, k, CH_RGB), lum(reference, k, CH_RGB));
        m.indirect.add(fi, ri);
        m.direct
            .add(at(img, k, CH_DIRECT), at(reference, k, CH_DIRECT));
        e2i += (li - lr).powi(2);
        e2b += (fb - rb).powi(2);
        sb += rb;
        let b = blocks.entry(((k % w) / 8, (k / w) / 8)).or_default();
        *b = [b[0] + li, b[1] + lr, b[2] + fb, b[3] + rb];
        m.per_instance
            .entry(id as usize - 1)
            .or_default()
            .add(fi, ri);
        if cl.leaf[k] { &mut m.leaf } else { &mut m.bark }.add(fi, ri);
        if cl.lit[k] { &mut m.lit } else { &mut m.shaded }.add(fi, ri);
    }
    let nf = m.indirect.pixels.max(1) as f64;
    m.beauty_reference = sb;
    let (sr, sb) = match whole {
        Some(w) => (luminance_rgb(w.indirect.reference), w.beauty_reference),
        None => (luminance_rgb(m.indirect.reference), sb),
    };
    let nb = blocks.len().max(1) as f64;
    let block_rmse = |e2: f64, total: f64| (e2 / nb).sqrt() / (total / nb).max(1e-30);
    let ind_e2: f64 = blocks.values().map(|b| (b[0] - b[1]).powi(2)).sum();
    let beauty_e2: f64 = blocks.values().map(|b| (b[2] - b[3]).powi(2)).sum();
    m.indirect_rmse = (e2i / nf).sqrt() / (sr / nf).max(1e-30);
    m.indirect_rmse_8x8 = block_rmse(ind_e2, sr);
    m.beauty_rmse = (e2b / nf).sqrt() / (sb / nf).max(1e-30);
    m.beauty_rmse_8x8 = block_rmse(beauty_e2, sb);
    m
}

/// A relative RMSE with a reference's own noise taken out: `noise` is the RMSE of a second
/// reference seed against the first, whose squared error is twice one reference's variance,
/// and one reference's variance is what an exact render would still show against it.
pub fn without_noise(rmse: f64, noise: f64) -> f64 {
    (rmse * rmse - 0.5 * noise * noise).max(0.0).sqrt()
}

/// `with` minus `without` in the light channels (beauty, direct, indirect), the rest from
/// `with`: the part of an image that one scene element (the ground) adds.
pub fn difference(with: &Pixels, without: &Pixels) -> Pixels {
    let mut d = with.clone();
    for (o, b) in d
        .data
        .chunks_mut(SHADE_CHANNELS)
        .zip(without.data.chunks(SHADE_CHANNELS))
    {
        for c in (CH_RGB..CH_RGB + 3)
            .chain(CH_DIRECT..CH_DIRECT + 3)
            .chain(CH_INDIRECT..CH_INDIRECT + 3)
        {
            o[c] -= b[c];
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image() -> Pixels {
        let mut px = Pixels::new(16, 8);
        for (k, p) in px.data.chunks_mut(SHADE_CHANNELS).enumerate() {
            p[CH_INDIRECT..CH_INDIRECT + 3].copy_from_slice(&[0.1, 0.2, 0.3]);
            p[CH_RGB] = 0.5;
            // Half the image the ground (id 0 at a finite depth), the rest two instances.
            p[CH_INSTANCE] = if k < 64 { 0.0 } else { 1.0 + (k % 2) as f32 };
            // The first row is sky: nothing met, no depth.
            p[CH_DEPTH] = if k < 16 { f32::INFINITY } else { 10.0 };
        }
        px
    }

    fn classes(px: &Pixels) -> Classes {
        let cam = Camera::from_def(&crate::config::CameraDef {
            position: [0.0, -10.0, 2.0],
            look_at: [0.0, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
            fov: 40.0,
        });
        Classes::of(px, &cam, &[([-100.0, -100.0], [100.0, 100.0])])
    }

    #[test]
    fn an_image_compared_with_itself_is_exact() {
        let px = image();
        let cl = classes(&px);
        let m = compare(&px, &px, &cl);
        assert_eq!(
            (m.indirect_ratio(), m.indirect_rmse, m.indirect_rmse_8x8),
            (1.0, 0.0, 0.0)
        );
        assert_eq!(
            (m.plant_pixels(), m.ground.pixels),
            (64, 48),
            "sky is not ground"
        );
        assert_eq!(
            m.ground_near.pixels, 48,
            "every ground point is inside the box"
        );
        let mut twice = px.clone();
        for p in twice.data.chunks_mut(SHADE_CHANNELS) {
            p[CH_INDIRECT] *= 2.0;
        }
        let m = compare(&twice, &px, &cl);
        // Red doubled alone: its band ratio is 2, the others 1, luminance in between.
        assert_eq!(m.indirect.band_ratios(), Some([2.0, 1.0, 1.0]));
        let l = m.indirect_ratio();
        let want = (0.2126 * 0.2 + 0.7152 * 0.2 + 0.0722 * 0.3)
            / (0.2126 * 0.1 + 0.7152 * 0.2 + 0.0722 * 0.3);
        assert!((l - want).abs() < 1e-6, "{l} against {want}");
        assert_eq!(m.ground.band_ratios(), Some([2.0, 1.0, 1.0]));
        assert_eq!(m.per_instance.len(), 2);
        assert!(m.leaf.pixels == 0 && m.bark.pixels == 64 && m.shaded.pixels == 64);
    }

    #[test]
    fn ground_points_outside_every_footprint_are_not_near() {
        let px = image();
        let cam = Camera::from_def(&crate::config::CameraDef {
            position: [0.0, -10.0, 2.0],
            look_at: [0.0, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
            fov: 40.0,
        });
        let cl = Classes::of(&px, &cam, &[([50.0, 50.0], [60.0, 60.0])]);
        assert!(cl.near.iter().all(|n| !n));
    }

    #[test]
    fn the_difference_of_two_images_keeps_only_what_one_adds() {
        let a = image();
        let mut b = a.clone();
        for p in b.data.chunks_mut(SHADE_CHANNELS) {
            p[CH_INDIRECT + 1] = 0.05;
        }
        let d = difference(&a, &b);
        let p = d.pixel(3, 5);
        assert!((p[CH_INDIRECT + 1] - 0.15).abs() < 1e-6 && p[CH_INDIRECT] == 0.0);
        assert_eq!(p[CH_INSTANCE], a.pixel(3, 5)[CH_INSTANCE]);
    }

    #[test]
    fn a_part_that_sums_to_nothing_has_its_error_relative_to_the_whole() {
        let whole = image();
        let cl = classes(&whole);
        let mut part = whole.clone();
        let mut part_ref = whole.clone();
        // A part of +-0.01 per pixel summing to zero in the reference, zero in the render.
        for (k, (p, q)) in part
            .data
            .chunks_mut(SHADE_CHANNELS)
            .zip(part_ref.data.chunks_mut(SHADE_CHANNELS))
            .enumerate()
        {
            let v = if k % 2 == 0 { 0.01 } else { -0.01 };
            p[CH_INDIRECT..CH_INDIRECT + 3].fill(0.0);
            q[CH_INDIRECT..CH_INDIRECT + 3].fill(v);
        }
        let m = compare_relative(&part, &part_ref, &cl, Some(&compare(&whole, &whole, &cl)));
        // Per pixel 0.01 of error against the whole's mean indirect luminance.
        let mean = 0.2126 * 0.1 + 0.7152 * 0.2 + 0.0722 * 0.3;
        assert!(
            (m.indirect_rmse - 0.01 / mean).abs() < 1e-5,
            "{}",
            m.indirect_rmse
        );
        assert!(m.indirect_rmse_8x8.is_finite() && m.indirect_rmse_8x8 < 1.0);
    }

    #[test]
    fn noise_comes_out_in_quadrature() {
        // A second seed at 0.2 means one reference's noise is 0.2 / sqrt 2.
        assert!((without_noise(0.2, 0.2) - (0.02f64).sqrt()).abs() < 1e-12);
        assert_eq!(without_noise(0.1, 0.2), 0.0);
    }
}
