//! Frame output: OpenEXR (scene-linear; beauty as half-float RGBA, extra layers as `direct.*`,
//! `indirect.*` (half) and `depth.Z`, `normal.*` (f32); one part, scanlines, ZIP, increasing y),
//! and an sRGB PNG preview. Both are written to a temporary name and renamed.

use std::path::{Path, PathBuf};

use exr::prelude::*;

use super::layout::{CH_DEPTH, CH_DIRECT, CH_INDIRECT, CH_NORMAL, SHADE_CHANNELS};
use super::pixels::Pixels;
use crate::config::Layer as OutLayer;
use crate::error::{Error, Result};
use crate::io::atomic::{write_atomic, Outputs};
use crate::io::srgb::srgb;

/// (layer, its name, channel names, first pixel channel, half precision).
const LAYERS: [(OutLayer, &str, [&str; 3], usize, bool); 4] = [
    (OutLayer::Direct, "direct", ["R", "G", "B"], CH_DIRECT, true),
    (
        OutLayer::Indirect,
        "indirect",
        ["R", "G", "B"],
        CH_INDIRECT,
        true,
    ),
    (OutLayer::Depth, "depth", ["Z", "", ""], CH_DEPTH, false),
    (
        OutLayer::Normal,
        "normal",
        ["X", "Y", "Z"],
        CH_NORMAL,
        false,
    ),
];

pub fn write_exr(path: &Path, px: &Pixels, layers: &[OutLayer]) -> Result<()> {
    write_atomic(path, &exr_bytes(path, px, layers, &[])?)
}

/// A rendered frame's files, committed together: the EXR at `exr` and, with `preview`, the
/// sRGB PNG beside it (same name, `.png`). Returns the paths written. `exr` must not end in
/// `.png`, or the preview would replace it.
pub fn write_frame(
    exr: &Path,
    px: &Pixels,
    layers: &[OutLayer],
    preview: bool,
) -> Result<Vec<PathBuf>> {
    let mut out = Outputs::default();
    let wrote = stage_frame(&mut out, exr, px, layers, &[], preview)?;
    out.commit()?;
    Ok(wrote)
}

/// [`write_frame`] with `extra` data layers, staged into `out` (committed by the caller with
/// the command's other files).
pub fn stage_frame(
    out: &mut Outputs,
    exr: &Path,
    px: &Pixels,
    layers: &[OutLayer],
    extra: &[ExtraLayer],
    preview: bool,
) -> Result<Vec<PathBuf>> {
    let ext = exr.extension().map(|e| e.to_string_lossy().to_lowercase());
    if ext.as_deref() == Some("png") {
        return Err(Error::invalid(
            "output",
            exr.display(),
            "name the EXR (e.g. frame.exr); its PNG preview is written beside it",
        ));
    }
    out.stage(exr, &exr_bytes(exr, px, layers, extra)?)?;
    let mut wrote = vec![exr.to_path_buf()];
    if preview {
        let png = exr.with_extension("png");
        check_finite(&png, px, &[], &[])?;
        out.stage(&png, &crate::io::png::encode(&png, &to_png(px))?)?;
        wrote.push(png);
    }
    Ok(wrote)
}

/// A data layer beside the pixels' own: `name.CHANNEL` in f32, one plane per channel.
pub struct ExtraLayer<'a> {
    pub name: &'a str,
    pub channels: Vec<(&'a str, Vec<f32>)>,
}

/// The EXR file's bytes (`path` only names it in errors).
fn exr_bytes(
    path: &Path,
    px: &Pixels,
    layers: &[OutLayer],
    extra: &[ExtraLayer],
) -> Result<Vec<u8>> {
    let size = Vec2(px.w as usize, px.h as usize);
    let n = size.area();
    let plane =
        |c: usize| -> Vec<f32> { (0..n).map(|k| px.data[k * SHADE_CHANNELS + c]).collect() };
    check_finite(path, px, layers, extra)?;
    let half = |c: usize| FlatSamples::F16(plane(c).into_iter().map(f16::from_f32).collect());
    let mut channels: Vec<AnyChannel<FlatSamples>> = ["R", "G", "B", "A"]
        .iter()
        .enumerate()
        .map(|(c, name)| AnyChannel::new(*name, half(c)))
        .collect();
    for (l, layer, names, first, is_half) in LAYERS {
        if !layers.contains(&l) {
            continue;
        }
        for (k, name) in names.iter().enumerate().filter(|(_, n)| !n.is_empty()) {
            let samples = if is_half {
                half(first + k)
            } else {
                FlatSamples::F32(
                    plane(first + k)
                        .into_iter()
                        .map(|v| if v.is_finite() { v } else { f32::MAX })
                        .collect(),
                )
            };
            channels.push(AnyChannel::new(format!("{layer}.{name}").as_str(), samples));
        }
    }
    for e in extra {
        for (name, plane) in &e.channels {
            assert_eq!(plane.len(), n, "extra layer {}.{name}", e.name);
            channels.push(AnyChannel::new(
                format!("{}.{name}", e.name).as_str(),
                FlatSamples::F32(plane.clone()),
            ));
        }
    }
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = Layer::new(
        size,
        LayerAttributes::named("forestcl"),
        encoding,
        AnyChannels::sort(channels.into()),
    );
    let mut bytes = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .non_parallel()
        .to_buffered(&mut bytes)
        .map_err(|e| Error::bad_file(path, format!("EXR encoding failed: {e}")))?;
    Ok(bytes.into_inner())
}

/// Largest finite half float: beauty and the half layers must fit.
const HALF_MAX: f32 = 65504.0;

/// Refuses an image whose written channels hold NaN or infinity (depth may be infinite: a
/// miss), or values beyond the half-float range in half layers, naming the layer and the
/// count: a bug must never look like a picture.
fn check_finite(path: &Path, px: &Pixels, layers: &[OutLayer], extra: &[ExtraLayer]) -> Result<()> {
    let n = (px.w * px.h) as usize;
    let count = |first: usize, k: usize, half: bool, depth: bool| {
        (0..n)
            .map(|p| px.data[p * SHADE_CHANNELS + first + k])
            .filter(|v| v.is_nan() || (!depth && (v.is_infinite() || (half && v.abs() > HALF_MAX))))
            .count()
    };
    let mut bad: Vec<(String, usize)> = vec![(
        "beauty".into(),
        (0..4).map(|k| count(0, k, true, false)).sum(),
    )];
    for (l, layer, names, first, half) in LAYERS {
        if layers.contains(&l) {
            let k = names.iter().filter(|c| !c.is_empty()).count();
            let b = (0..k)
                .map(|c| count(first, c, half, l == OutLayer::Depth))
                .sum();
            bad.push((layer.into(), b));
        }
    }
    for e in extra {
        let b = e
            .channels
            .iter()
            .map(|(_, p)| p.iter().filter(|v| !v.is_finite()).count())
            .sum();
        bad.push((e.name.into(), b));
    }
    let bad: Vec<String> = bad
        .into_iter()
        .filter(|b| b.1 > 0)
        .map(|(l, c)| format!("layer {l}: {c} values"))
        .collect();
    if bad.is_empty() {
        return Ok(());
    }
    Err(Error::NotFinite {
        path: path.into(),
        detail: format!(
            "non-finite or out-of-range (|v| > {HALF_MAX} in half layers) pixels, {}: nothing was written",
            bad.join(", ")
        ),
    })
}

/// The beauty pass, sRGB-encoded (clipped to [0, 1]).
pub fn to_png(px: &Pixels) -> image::RgbImage {
    image::RgbImage::from_fn(px.w, px.h, |x, y| {
        let p = px.pixel(x, y);
        image::Rgb([srgb(p[0]), srgb(p[1]), srgb(p[2])])
    })
}

pub fn write_png(path: &Path, px: &Pixels) -> Result<()> {
    check_finite(path, px, &[], &[])?;
    crate::io::png::write_png(path, &to_png(px))
}

/// Reads the beauty RGBA of an EXR (any layout exr reads) as linear f32, row-major.
pub fn read_exr_rgba(path: &Path) -> Result<(u32, u32, Vec<[f32; 4]>)> {
    let img = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![[0.0f32; 4]; res.area()]),
        |(w, v), pos, (r, g, b, a): (f32, f32, f32, f32)| v[pos.y() * *w + pos.x()] = [r, g, b, a],
    )
    .map_err(|e| Error::bad_file(path, format!("cannot read EXR: {e}")))?;
    let size = img.layer_data.size;
    Ok((
        size.width() as u32,
        size.height() as u32,
        img.layer_data.channel_data.pixels.1,
    ))
}
