//! Compression benchmark on the canopy scene (scenes/canopy.toml: five models, 42 instances):
//! for a few thresholds, the compression ratio, the image RMSE against the uncompressed render
//! and the frame time with compressed bakes against plain ones: medians of 9 interleaved pairs
//! of renders in one run, and the median of the pairs' ratios (960 x 540, 1 spp). Targets (issue 6): >= 6.2 : 1 at image RMSE <= 0.00843, goal
//! 10 : 1; decompression adds <= 20 % to frame time.
//!
//! Run: `cargo bench --bench compress`. Plant bakes come from the bake cache (FORESTCL_CACHE
//! or ~/.cache/forestcl), at lattice 64 unless FORESTCL_BENCH_SIZE says otherwise (the
//! paper's figures are at 128; a first bake at 128 takes about 10 minutes here). Writes
//! target/bench/compress.csv and its SVG plots.

mod common;

use std::path::Path;

use common::stream_triad;
use forestcl::compress::{Codec, Precision};
use forestcl::config::CompressMode;
use forestcl::render::job::prepare;
use forestcl::report::compression::{sweep, write, PAPER_RMSE};

fn main() {
    let size: usize = std::env::var("FORESTCL_BENCH_SIZE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64);
    let mut s = common::canopy(size);
    s.config.compression.mode = CompressMode::Off;
    let mut p = prepare(
        &common::runtime(),
        s,
        &forestcl::pipeline::Cache::locate(None).dir,
        |_, _, _| {},
    )
    .unwrap();
    let (spec, list) = common::canopy_frame();
    let codecs = [
        (0.0, Precision::F32),
        (0.0, Precision::F16),
        (0.005, Precision::F16),
        (0.02, Precision::F16),
        (0.08, Precision::F16),
    ]
    .map(|(threshold, precision)| Codec {
        threshold,
        precision,
    });
    let rows = sweep(&mut p, &spec, &list, &codecs, 9, |_, _| {}).unwrap();
    println!(
        "canopy at lattice {size}: {:.0} MB of plain bakes; memory bandwidth (stream triad) {:.1} GB/s",
        rows[0].raw_bytes as f64 / 1048576.0,
        stream_triad()
    );
    println!("threshold prec   ratio  image RMSE  8-bit RMSE  frame s  plain s  overhead  shade s  plain shade s");
    for r in &rows {
        println!(
            "{:>9} {:>4} {:>7.2} {:>11.3e} {:>11.3e} {:>8.4} {:>8.4} {:>+8.1}% {:>8.4} {:>14.4}",
            r.codec.threshold,
            format!("{:?}", r.codec.precision).to_lowercase(),
            r.ratio(),
            r.image_rmse,
            r.display_rmse,
            r.frame_s,
            r.plain_frame_s,
            100.0 * r.overhead,
            r.shade_s,
            r.plain_shade_s
        );
    }
    let best = rows
        .iter()
        .filter(|r| r.worst_rmse() <= PAPER_RMSE)
        .map(|r| r.ratio())
        .fold(0.0, f64::max);
    let worst = rows.iter().map(|r| r.overhead).fold(f64::MIN, f64::max);
    println!(
        "best ratio at image RMSE <= {PAPER_RMSE}: {best:.1} : 1 (target 6.2: {}; goal 10: {}); largest frame-time overhead {:+.1} % (target <= 20 %: {})",
        if best >= 6.2 { "met" } else { "MISSED" },
        if best >= 10.0 { "met" } else { "missed" },
        100.0 * worst,
        if worst <= 0.20 { "met" } else { "MISSED" }
    );
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    write(
        &dir.join("compress.csv"),
        &rows,
        &format!("Canopy, lattice {size}"),
    )
    .unwrap();
}
