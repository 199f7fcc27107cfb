//! `forestcl compress-report [SCENE] [-o DIR]`: sweeps the compression threshold and writes,
//! per threshold, the compression ratio, the baked field's RMSE, the image RMSE against the
//! uncompressed render and the frame time, as CSV with two SVG plots and the frames as PNG.

use std::path::PathBuf;

use clap::Args;
use forestcl::compress::{Codec, Precision};
use forestcl::config::CompressMode;
use forestcl::render::job::{default_tiles, prepare};
use forestcl::render::output::write_png;
use forestcl::render::request::FrameRequest;
use forestcl::report::compression::{sweep, write, PAPER_RMSE};

#[derive(Args)]
pub struct CompressReportArgs {
    /// Scene TOML; default: the built-in default forest.
    scene: Option<PathBuf>,
    /// Output folder: compression.csv, compression.svg, compression-time.svg and the frames.
    #[arg(short, long, default_value = "compress-report")]
    out: PathBuf,
    /// Thresholds to sweep, relative to each field's largest value. A first row at 0 with
    /// f32 coefficients checks exactness.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,0.0025,0.005,0.01,0.02,0.04,0.08,0.16"
    )]
    thresholds: Vec<f32>,
    /// Coefficient precision for the sweep: f16 or f32.
    #[arg(long, value_enum, default_value = "f16")]
    precision: Precision,
    /// Image size, e.g. 512x512 (default: the scene's).
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::size)]
    size: Option<(u32, u32)>,
    /// Sun azimuth and elevation in degrees (default: the scene's).
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::pair)]
    sun: Option<(f64, f64)>,
    /// Renders per measurement; the median is reported.
    #[arg(long, value_parser = super::values::count::<usize>, default_value_t = 3)]
    repeat: usize,
    /// Bake cache folder (default: $FORESTCL_CACHE, else ~/.cache/forestcl).
    #[arg(long)]
    cache: Option<PathBuf>,
}

pub fn run(a: CompressReportArgs) -> anyhow::Result<()> {
    let mut scene = forestcl::pipeline::load_scene(a.scene.as_deref())?;
    for &t in &a.thresholds {
        anyhow::ensure!(
            t.is_finite() && (0.0..1.0).contains(&t),
            "invalid threshold {t}: must lie in [0, 1)"
        );
    }
    anyhow::ensure!(a.repeat >= 1, "invalid --repeat 0");
    // The sweep compresses the plain bakes itself.
    scene.config.compression.mode = CompressMode::Off;
    let spec = FrameRequest {
        size: a.size,
        sun: a.sun,
        ..Default::default()
    }
    .resolve(&scene)?;
    let cache = forestcl::pipeline::Cache::locate(a.cache.as_deref());
    println!(
        "{}; {} renders per measurement",
        super::render::frame_line(&scene, &spec),
        a.repeat
    );
    let bar = forestcl::progress::bar(0, "bake");
    let rt = forestcl::kernels::runtime()?;
    let mut prep = prepare(&rt, scene, &cache.dir, |model, done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(model.to_string());
    })?;
    bar.finish_and_clear();
    super::warn_unconverged(prep.baked());
    let mut codecs = vec![Codec {
        threshold: 0.0,
        precision: Precision::F32,
    }];
    codecs.extend(a.thresholds.iter().map(|&t| Codec {
        threshold: t,
        precision: a.precision,
    }));
    std::fs::create_dir_all(&a.out).map_err(|e| anyhow::anyhow!("{}: {e}", a.out.display()))?;
    let list = default_tiles(spec.width, spec.height);
    let bar = forestcl::progress::bar(codecs.len() as u64, "sweep");
    println!(
        "{:>9} {:>4} {:>7} {:>9} {:>10} {:>10} {:>10} {:>10} {:>8} {:>8} {:>8}",
        "threshold",
        "prec",
        "ratio",
        "MB",
        "field/max",
        "image",
        "image 8b",
        "plants 8b",
        "frame s",
        "plain s",
        "overhead"
    );
    let out = a.out.clone();
    let rows = sweep(&mut prep, &spec, &list, &codecs, a.repeat, |r, img| {
        bar.suspend(|| {
            println!(
                "{:>9} {:>4} {:>7.2} {:>9.1} {:>10.3e} {:>10.3e} {:>10.3e} {:>10.3e} {:>8.4} {:>8.4} {:>+7.1}%",
                r.codec.threshold,
                format!("{:?}", r.codec.precision).to_lowercase(),
                r.ratio(),
                r.bytes as f64 / 1048576.0,
                r.field_rmse_rel,
                r.image_rmse,
                r.display_rmse,
                r.plant_display_rmse,
                r.frame_s,
                r.plain_frame_s,
                100.0 * r.overhead
            )
        });
        let name =
            format!("frame-{}-{:?}.png", r.codec.threshold, r.codec.precision).to_lowercase();
        if let Err(e) = write_png(&out.join(name), img) {
            bar.suspend(|| eprintln!("warning: {e}"));
        }
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    if let Some(r) = rows.first() {
        println!(
            "stored blocks (reached by a triangle): {} of {} ({:.1} %); uncompressed bakes {:.1} MB",
            r.stored_blocks,
            r.blocks,
            100.0 * r.stored_blocks as f64 / r.blocks.max(1) as f64,
            r.raw_bytes as f64 / 1048576.0
        );
    }
    let csv = a.out.join("compression.csv");
    write(
        &csv,
        &rows,
        &format!("Bake compression: {}", prep.scene().source),
    )?;
    let best = rows
        .iter()
        .filter(|r| r.worst_rmse() <= PAPER_RMSE)
        .max_by(|x, y| x.ratio().total_cmp(&y.ratio()));
    if let Some(b) = best {
        println!(
            "highest ratio at image RMSE <= {PAPER_RMSE} (linear and 8-bit): {:.2} : 1 (threshold {}, RMSE {:.2e} linear, {:.2e} 8-bit; image RMS {:.3})",
            b.ratio(),
            b.codec.threshold,
            b.image_rmse,
            b.display_rmse,
            b.image_mean
        );
    }
    println!(
        "wrote {}, {}, {} and the frames",
        csv.display(),
        csv.with_extension("svg").display(),
        a.out.join("compression-time.svg").display()
    );
    Ok(())
}
