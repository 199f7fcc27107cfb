//! `forestcl animate [SCENE] --frames 1-24 -o out/frame.####.exr`: a sun animation along the
//! scene's `[animation]` path. The bake is done once for all frames. Farm conventions: `--frame N`
//! renders one frame (for job arrays); existing frames are skipped unless `--overwrite`; every
//! frame is written to a temporary name and renamed, so a killed job leaves no half frame.
//! Under mpirun, frames are shared round-robin among ranks.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use forestcl::dist::Comm;
use forestcl::pipeline::Cache;
use forestcl::pipeline::Reach;
use forestcl::render::animation::{frame_path, parse_frames};
use forestcl::render::job::default_tiles;
use forestcl::render::output::write_frame;
use forestcl::render::request::{AnimationRequest, FrameRequest};

#[derive(Args)]
pub struct AnimateArgs {
    /// Scene TOML; default: the built-in default forest.
    scene: Option<PathBuf>,
    /// Frame range, e.g. 1-24 (default: all frames of [animation]).
    #[arg(long, value_parser = parse_frames)]
    frames: Option<(u32, u32)>,
    /// Render only this frame (job arrays).
    #[arg(long, value_parser = super::values::count::<u32>, conflicts_with = "frames")]
    frame: Option<u32>,
    /// Image size, e.g. 640x360 (default: the scene's).
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::size)]
    size: Option<(u32, u32)>,
    /// Output pattern; the run of # is the zero-padded frame number. A PNG goes beside each.
    #[arg(short, long, default_value = "frames/frame.####.exr")]
    out: String,
    /// Re-render frames that already exist.
    #[arg(long)]
    overwrite: bool,
    /// Also write a contact sheet of the range's frames (PNG).
    #[arg(long)]
    sheet: Option<PathBuf>,
    /// Only assemble the contact sheet from frames already rendered.
    #[arg(long, requires = "sheet")]
    sheet_only: bool,
    #[arg(long)]
    cache: Option<PathBuf>,
}

pub fn run(a: AnimateArgs) -> anyhow::Result<()> {
    super::ranks::with_ranks(|comm| animate(a, comm))
}

fn animate(a: AnimateArgs, comm: &Comm) -> anyhow::Result<()> {
    let root = comm.is_root();
    let scene = forestcl::pipeline::load_scene(a.scene.as_deref())?;
    let anim = scene.config.animation.clone();
    let (first, last) = AnimationRequest {
        frames: a.frames,
        frame: a.frame,
    }
    .resolve(&anim)?;
    let mut spec = FrameRequest {
        size: a.size,
        ..Default::default()
    }
    .resolve(&scene)?;
    frame_path(&a.out, first)?;
    let all: Vec<u32> = (first..=last).collect();
    if a.sheet_only {
        if root {
            write_sheet(&a, &all)?;
        }
        return Ok(());
    }
    let todo: Vec<u32> = all
        .iter()
        .copied()
        .filter(|&n| a.overwrite || !Path::new(&frame_path(&a.out, n).unwrap()).exists())
        .collect();
    if root {
        println!(
            "{}: frames {first}-{last}, {} to render ({} exist), {} rank(s)",
            scene.source,
            todo.len(),
            all.len() - todo.len(),
            comm.size
        );
        super::warn_scene(&scene);
    }
    if todo.is_empty() {
        if root && a.sheet.is_some() {
            write_sheet(&a, &all)?;
        }
        return Ok(());
    }
    let cache = Cache::locate(a.cache.as_deref());
    if root {
        let first = PathBuf::from(frame_path(&a.out, todo[0])?);
        forestcl::io::atomic::clean_stale(first.parent().unwrap_or(Path::new(".")));
    }
    let bar = forestcl::progress::bar_on(root, 1, "bake");
    // The bake covers the suns of the frames to render, once.
    let reach = Reach::Suns(todo.iter().map(|&n| anim.sun_at(n)).collect());
    let prep = super::prepare_on_ranks(scene, &reach, &cache, comm, &mut |m, d, t| {
        bar.set_length(t as u64);
        bar.set_position(d as u64);
        bar.set_message(m.to_string());
    });
    bar.finish_and_clear();
    let mut prep = prep?;
    super::ranks::injected_failure(comm, "animate")?;
    if root {
        super::warn_unconverged(prep.baked());
    }
    // Each rank renders whole frames (dist::frames), so its tiles need not be shared.
    let list = default_tiles(spec.width, spec.height);
    let bar = forestcl::progress::bar_on(root, todo.len() as u64, "frames");
    let t = Instant::now();
    let mine = forestcl::dist::frames::mine(&todo, comm);
    for n in &mine {
        let (az, el) = anim.sun_at(*n);
        spec.sun_azimuth = az;
        spec.sun_elevation = el;
        let (img, _) = prep.render(&spec, &list, |_| {})?;
        let path = PathBuf::from(frame_path(&a.out, *n)?);
        write_frame(&path, &img, &prep.scene().config.output.layers, true)?;
        prep.recycle(img);
        bar.inc(1);
        if !root || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            println!(
                "rank {}: frame {n} (sun {az:.1}, {el:.1}) -> {}",
                comm.rank,
                path.display()
            );
        }
    }
    bar.finish_and_clear();
    comm.barrier();
    if root {
        println!(
            "{} frames in {:.1} s ({:.2} s per frame on {} rank(s)); rank 0 {}",
            todo.len(),
            t.elapsed().as_secs_f64(),
            t.elapsed().as_secs_f64() / todo.len() as f64 * comm.size as f64,
            comm.size,
            forestcl::budget::peak_line()
        );
        if a.sheet.is_some() {
            write_sheet(&a, &all)?;
        }
    }
    Ok(())
}

/// A grid of thumbnails of the frames' PNG previews, each labelled by its position.
fn write_sheet(a: &AnimateArgs, frames: &[u32]) -> anyhow::Result<()> {
    let sheet = a.sheet.as_ref().expect("sheet path");
    let thumbs: Vec<image::RgbImage> = frames
        .iter()
        .filter_map(|&n| {
            let p = PathBuf::from(frame_path(&a.out, n).ok()?).with_extension("png");
            image::open(&p)
                .ok()
                .map(|i| i.thumbnail(240, 240).to_rgb8())
        })
        .collect();
    anyhow::ensure!(
        !thumbs.is_empty(),
        "no frame previews to assemble (render the frames first)"
    );
    let (w, h) = (thumbs[0].width(), thumbs[0].height());
    let cols = (thumbs.len() as f64).sqrt().ceil() as u32;
    let rows = (thumbs.len() as u32).div_ceil(cols);
    let mut img =
        image::RgbImage::from_pixel(cols * (w + 4), rows * (h + 4), image::Rgb([20, 20, 20]));
    for (k, t) in thumbs.iter().enumerate() {
        let (x, y) = ((k as u32 % cols) * (w + 4), (k as u32 / cols) * (h + 4));
        image::imageops::replace(&mut img, t, x as i64 + 2, y as i64 + 2);
    }
    forestcl::io::png::write_png(sheet, &img)?;
    println!(
        "contact sheet of {} frames: {}",
        thumbs.len(),
        sheet.display()
    );
    Ok(())
}
