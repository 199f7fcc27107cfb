//! Error against size and run time of the bake compression (the paper's section 4.2 result,
//! on our scenes): for each threshold, the compression ratio, the RMSE of the baked fields,
//! the image RMSE against the uncompressed render, and the frame time against the
//! uncompressed frame time measured just before it.

use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

use crate::compress::bake::{bake_blocks, FieldError};
use crate::compress::{Codec, CompressedBake};
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::io::svg::{log_plot, Series};
use crate::pipeline::BakeData;
use crate::render::camera::Tile;
use crate::render::job::{FrameSpec, Prepared};
use crate::render::lighting::bake_set;

/// The paper's image RMSE at 6.2 : 1.
pub const PAPER_RMSE: f64 = 0.00843;

#[derive(Clone, Debug)]
pub struct Row {
    pub codec: Codec,
    pub bytes: usize,
    pub raw_bytes: usize,
    /// Blocks stored (reached by some triangle) and all blocks, over the models.
    pub stored_blocks: usize,
    pub blocks: usize,
    pub field_rmse: f64,
    /// Field RMSE over the largest field value.
    pub field_rmse_rel: f64,
    /// RGB over all pixels, against the uncompressed render: linear values, and the 8-bit
    /// sRGB values of the PNGs as [0, 1] (what an image viewer compares).
    pub image_rmse: f64,
    pub display_rmse: f64,
    /// The 8-bit RMSE over the pixels that show plants only (the rest cannot change).
    pub plant_display_rmse: f64,
    /// Root mean square of the uncompressed render's linear RGB, for scale.
    pub image_mean: f64,
    /// Median frame seconds, compressed and (measured just before) uncompressed.
    pub frame_s: f64,
    pub plain_frame_s: f64,
    pub shade_s: f64,
    pub plain_shade_s: f64,
    /// Median over the interleaved pairs of compressed over plain frame time, minus 1: the
    /// cost of decompression, less exposed to the machine's drift than a ratio of medians.
    pub overhead: f64,
}

impl Row {
    pub fn ratio(&self) -> f64 {
        self.raw_bytes as f64 / self.bytes.max(1) as f64
    }

    /// The larger of the two image RMSEs: what the paper's target is held against.
    pub fn worst_rmse(&self) -> f64 {
        self.image_rmse.max(self.display_rmse)
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Frame and shade seconds of one render, and the image.
fn timed(p: &mut Prepared, f: &FrameSpec, tiles: &[Tile]) -> Result<(f64, f64, Vec<f32>)> {
    let t0 = Instant::now();
    let (px, tm) = p.render(f, tiles, |_| {})?;
    Ok((t0.elapsed().as_secs_f64(), tm.shade, px.data))
}

/// Renders `repeat` times with the plain and the compressed bakes alternately (so the
/// machine's drift falls on both alike); median seconds (plain frame and shade, compressed
/// frame and shade, and the per-pair frame ratio), and the images.
fn interleaved(
    p: &mut Prepared,
    plain: &crate::render::lighting::BakeSet,
    set: &crate::render::lighting::BakeSet,
    f: &FrameSpec,
    tiles: &[Tile],
    repeat: usize,
) -> Result<([f64; 5], Vec<f32>, Vec<f32>)> {
    // The overhead is measured against a whole frame, camera rays traced each time.
    p.set_keep_camera_hits(false);
    let mut t: [Vec<f64>; 5] = Default::default();
    let (mut want, mut got) = (Vec::new(), Vec::new());
    for _ in 0..repeat.max(1) {
        p.upload_bakes(plain)?;
        let (frame, shade, img) = timed(p, f, tiles)?;
        t[0].push(frame);
        t[1].push(shade);
        want = img;
        p.upload_bakes(set)?;
        let (frame, shade, img) = timed(p, f, tiles)?;
        t[2].push(frame);
        t[3].push(shade);
        t[4].push(frame / t[0].last().unwrap() - 1.0);
        got = img;
    }
    Ok((t.map(median), want, got))
}

/// RMSE of RGB between two images, of `map`ped values, over all pixels or (`plants`) those
/// showing a plant in `b`.
fn rgb_rmse(a: &[f32], b: &[f32], map: impl Fn(f32) -> f64, plants: bool) -> f64 {
    use crate::render::layout::{CH_INSTANCE, SHADE_CHANNELS};
    let (mut s, mut n) = (0.0f64, 0usize);
    for (x, y) in a.chunks(SHADE_CHANNELS).zip(b.chunks(SHADE_CHANNELS)) {
        if plants && y[CH_INSTANCE] == 0.0 {
            continue;
        }
        for c in 0..3 {
            s += (map(x[c]) - map(y[c])).powi(2);
            n += 1;
        }
    }
    (s / n.max(1) as f64).sqrt()
}

fn display(v: f32) -> f64 {
    crate::io::srgb::srgb(v) as f64 / 255.0
}

/// Sweeps `codecs` on `p`, whose bakes must be plain (prepared with compression off).
/// `on_row` sees each row and the compressed image as it is done.
pub fn sweep(
    p: &mut Prepared,
    f: &FrameSpec,
    tiles: &[Tile],
    codecs: &[Codec],
    repeat: usize,
    mut on_row: impl FnMut(&Row, &crate::render::pixels::Pixels),
) -> Result<Vec<Row>> {
    // Held aside while frames render (set_frame reads the bake set, not these).
    let bakes = p.take_bakes();
    let rows = sweep_with(p, &bakes, f, tiles, codecs, repeat, &mut on_row);
    p.restore_bakes(bakes);
    rows
}

fn sweep_with(
    p: &mut Prepared,
    bakes: &[Option<crate::pipeline::CachedBake>],
    f: &FrameSpec,
    tiles: &[Tile],
    codecs: &[Codec],
    repeat: usize,
    on_row: &mut dyn FnMut(&Row, &crate::render::pixels::Pixels),
) -> Result<Vec<Row>> {
    let mut plain = Vec::new();
    let mut blocks = Vec::new();
    for (k, b) in bakes.iter().enumerate() {
        match b.as_ref().map(|c| &c.bake) {
            Some(BakeData::Plain(b)) => {
                blocks.push(Some(bake_blocks(b, &p.scene().models[k].geometry.mesh)?));
                plain.push(Some(b));
            }
            Some(BakeData::Compressed(_)) => {
                return Err(Error::Unsupported {
                    detail: "compress-report needs plain bakes, and this scene's are compressed"
                        .into(),
                })
            }
            None => {
                blocks.push(None);
                plain.push(None);
            }
        }
    }
    if plain.iter().all(|b| b.is_none()) {
        return Err(Error::Unsupported {
            detail:
                "compress-report: the scene uses no baked light, so there is nothing to compress"
                    .into(),
        });
    }
    let plain_set = bake_set(
        &bakes
            .iter()
            .map(|b| b.as_ref().map(|c| &c.bake))
            .collect::<Vec<_>>(),
    )?;
    // A warm-up: kernels compile for new work sizes on first use.
    timed(p, f, tiles)?;
    let mut rows = Vec::new();
    for codec in codecs {
        let packed: Vec<Option<CompressedBake>> = plain
            .iter()
            .zip(&blocks)
            .map(|(b, u)| match (b, u) {
                (Some(b), Some(u)) => CompressedBake::with_blocks(b, u, *codec).map(Some),
                _ => Ok(None),
            })
            .collect::<Result<_>>()?;
        let mut err = FieldError::default();
        for (c, b) in packed.iter().zip(&plain) {
            if let (Some(c), Some(b)) = (c, b) {
                err = err.merged(c.field_error(b));
            }
        }
        let data: Vec<Option<BakeData>> = packed
            .into_iter()
            .map(|c| c.map(BakeData::Compressed))
            .collect();
        let set = bake_set(&data.iter().map(|d| d.as_ref()).collect::<Vec<_>>())?;
        let ([plain_frame_s, plain_shade_s, frame_s, shade_s, overhead], want, got) =
            interleaved(p, &plain_set, &set, f, tiles, repeat)?;
        let (mut bytes, mut raw_bytes, mut stored_blocks, mut all_blocks) = (0, 0, 0, 0);
        for d in data.iter().flatten() {
            if let BakeData::Compressed(c) = d {
                bytes += c.bytes();
                raw_bytes += c.raw_bytes();
                stored_blocks += c.stored_blocks();
                all_blocks += c.index.len();
            }
        }
        let row = Row {
            codec: *codec,
            bytes,
            raw_bytes,
            stored_blocks,
            blocks: all_blocks,
            field_rmse: err.rmse(),
            field_rmse_rel: err.rmse() / err.max.max(f64::MIN_POSITIVE),
            image_rmse: rgb_rmse(&got, &want, |v| v as f64, false),
            display_rmse: rgb_rmse(&got, &want, display, false),
            plant_display_rmse: rgb_rmse(&got, &want, display, true),
            image_mean: rgb_rmse(&want, &vec![0.0; want.len()], |v| v as f64, false),
            frame_s,
            plain_frame_s,
            shade_s,
            plain_shade_s,
            overhead,
        };
        let img = crate::render::pixels::Pixels {
            w: f.width,
            h: f.height,
            data: got,
        };
        on_row(&row, &img);
        rows.push(row);
    }
    p.upload_bakes(&plain_set)?;
    Ok(rows)
}

/// Writes `rows` to `csv`, and beside it `.svg` (error against ratio) and `-time.svg`.
pub fn write(csv: &Path, rows: &[Row], title: &str) -> Result<()> {
    let mut s = String::from(
        "threshold,precision,ratio,bytes,raw_bytes,stored_blocks,blocks,field_rmse,field_rmse_rel,image_rmse,display_rmse,plant_display_rmse,image_rms,frame_s,plain_frame_s,frame_overhead,shade_s,plain_shade_s\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:?},{:.3},{},{},{},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.4},{:.4},{:.4},{:.4},{:.4}",
            r.codec.threshold,
            r.codec.precision,
            r.ratio(),
            r.bytes,
            r.raw_bytes,
            r.stored_blocks,
            r.blocks,
            r.field_rmse,
            r.field_rmse_rel,
            r.image_rmse,
            r.display_rmse,
            r.plant_display_rmse,
            r.image_mean,
            r.frame_s,
            r.plain_frame_s,
            r.overhead,
            r.shade_s,
            r.plain_shade_s
        );
    }
    write_atomic(csv, s.as_bytes())?;
    // One curve per quantity, against the compression ratio.
    let curve = |label: &'static str, colour: &'static str, v: fn(&Row) -> f64| Series {
        dots: false,
        label,
        colour,
        points: rows.iter().map(|r| (r.ratio(), v(r))).collect(),
    };
    let xmax = rows.iter().map(|r| r.ratio()).fold(1.0, f64::max);
    let err = [
        curve("image RMSE (linear)", "#c0392b", |r| r.image_rmse),
        curve("image RMSE (8-bit sRGB)", "#e67e22", |r| r.display_rmse),
        curve("8-bit, plant pixels", "#8e44ad", |r| r.plant_display_rmse),
        curve("field RMSE / max", "#2471a3", |r| r.field_rmse_rel),
        Series {
            dots: false,
            label: "paper: 0.00843",
            colour: "#7f8c8d",
            points: vec![(0.0, PAPER_RMSE), (xmax, PAPER_RMSE)],
        },
    ];
    let xlabel = "compression ratio (uncompressed / compressed bytes)";
    let svg = log_plot(title, xlabel, "RMSE", &err);
    write_atomic(&csv.with_extension("svg"), svg.as_bytes())?;
    let time = [
        curve("compressed", "#c0392b", |r| r.frame_s),
        curve("uncompressed", "#2471a3", |r| r.plain_frame_s),
    ];
    let svg = log_plot(title, xlabel, "frame seconds (median)", &time);
    let stem = csv
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    write_atomic(
        &csv.with_file_name(format!("{stem}-time.svg")),
        svg.as_bytes(),
    )
}
